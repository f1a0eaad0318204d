#!/usr/bin/env bash
# Builds the planecal Python package from this checkout into a virtual environment, checks the
# type stub against the built module (mypy's stubtest) and runs its pytest suite. The exit code
# is pytest's, 1 when the stub disagrees with the module, or 2 when the set-up itself fails.
#
#   crates/planecal-py/run-tests.sh [pytest args...]
#
# Environment:
#   PLANECAL_VENV       venv to use; created when missing, reused (planecal reinstalled) when it
#                       already is a venv. Default: a temporary directory, removed at the end.
#   PLANECAL_WITH_PIN   1 (default) installs `pin example-robot-data` for the Pinocchio
#                       cross-checks (≈15 s from PyPI); 0 skips them (those tests are skipped).
#   PLANECAL_WITH_PLOT  1 (default) installs matplotlib for the plot tests; 0 skips them.
#   PYTHON              interpreter that creates the venv (default: python3).
#   PLANECAL_PIP_ARGS   extra arguments for every `pip install` (e.g. an index URL).
#   PLANECAL_CARGO_TARGET_DIR
#                       cargo target directory of the build (default: the workspace's `target/`,
#                       shared with cargo: another build holding the lock just makes this wait).
#
# Cold build ≈3–5 min on 2 cores; warm well under a minute. A cargo build of the workspace that
# relinks the extension while maturin packs it can corrupt the wheel: the installed module is
# imported right away and the build retried once when that fails.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
python="${PYTHON:-python3}"
with_pin="${PLANECAL_WITH_PIN:-1}"
with_plot="${PLANECAL_WITH_PLOT:-1}"
read -r -a pip_extra <<<"${PLANECAL_PIP_ARGS:-}"

cleanup_dir=""
if [[ -n "${PLANECAL_VENV:-}" ]]; then
    venv="$PLANECAL_VENV"
    if [[ -e "$venv" && ! -f "$venv/pyvenv.cfg" ]] && [[ -n "$(ls -A "$venv" 2>/dev/null)" ]]; then
        echo "run-tests.sh: PLANECAL_VENV=$venv exists and is not a virtual environment; refusing to touch it" >&2
        exit 2
    fi
else
    cleanup_dir="$(mktemp -d "${TMPDIR:-/tmp}/planecal-venv.XXXXXX")"
    venv="$cleanup_dir/venv"
    trap 'rm -rf "$cleanup_dir"' EXIT
fi

step() { echo "==> $*" >&2; }
fail() { echo "run-tests.sh: $*" >&2; exit 2; }

if [[ ! -f "$venv/pyvenv.cfg" ]]; then
    step "creating venv $venv"
    "$python" -m venv "$venv" || fail "could not create a venv with $python"
fi
py="$venv/bin/python"
pip=("$py" -m pip install --disable-pip-version-check "${pip_extra[@]}")

step "installing test requirements"
"${pip[@]}" -q numpy pytest mypy || fail "pip could not install numpy, pytest and mypy"
if [[ "$with_plot" == 1 ]]; then
    "${pip[@]}" -q matplotlib || echo "run-tests.sh: matplotlib did not install; the plot tests will be skipped" >&2
fi
if [[ "$with_pin" == 1 ]]; then
    start=$SECONDS
    if "${pip[@]}" -q pin example-robot-data; then
        step "pin + example-robot-data installed in $((SECONDS - start)) s"
    else
        echo "run-tests.sh: pin/example-robot-data did not install; the Pinocchio tests will be skipped" >&2
    fi
fi

if [[ -n "${PLANECAL_CARGO_TARGET_DIR:-}" ]]; then
    export CARGO_TARGET_DIR="$PLANECAL_CARGO_TARGET_DIR"
fi
installed() { (cd "$venv" && "$py" -c "import planecal, numpy; planecal.Model.puma560().fk(numpy.zeros(6))") >/dev/null 2>&1; }
for attempt in 1 2; do
    step "building and installing planecal from $here (attempt $attempt)"
    start=$SECONDS
    if "${pip[@]}" --force-reinstall --no-deps --no-cache-dir "$here" && installed; then
        step "planecal built and installed in $((SECONDS - start)) s"
        break
    fi
    [[ $attempt == 2 ]] && fail "building or importing the planecal package failed"
    echo "run-tests.sh: the build or the import failed; retrying once" >&2
done

# Run from outside the source tree so `import planecal` is the installed package, and keep
# pytest's and mypy's caches out of the checkout.
cd "$venv"
step "checking the type stub against the module (mypy.stubtest)"
"$py" -m mypy.stubtest planecal._planecal --allowlist "$here/stubtest-allowlist.txt" \
    || { echo "run-tests.sh: python/planecal/_planecal.pyi disagrees with the built module (above)" >&2; exit 1; }
set +e
"$py" -m pytest -p no:cacheprovider "$here/tests" "$@"
status=$?
set -e
exit $status
