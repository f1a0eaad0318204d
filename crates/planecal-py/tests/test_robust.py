"""Hostile use of the Python front: Ctrl-C during long calls, and settings that would switch a
guard off silently (NaN, negative) — the same rules as the CLI's, from the core's validators.

The interrupt tests run a fresh interpreter (so the long call is also the first call that
touches numpy arrays), send it SIGINT once it is inside the call, and require a
KeyboardInterrupt — not a PanicException, not minutes of waiting — within a generous 10 s;
the measured latency is printed (docs/cli.md quotes it).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import planecal as pc

# Generous against the < 1 s measured, so a loaded CI machine does not fail it.
INTERRUPT_BOUND_S = 10.0
# Time given to the child to enter the long call after it says it is about to.
SETTLE_S = 1.0


def interrupt_latency(call: str) -> float:
    """Runs `call` in a fresh interpreter, sends SIGINT after SETTLE_S, returns the seconds
    from the signal to the child's exit; asserts it raised KeyboardInterrupt."""
    script = textwrap.dedent(
        f"""
        import sys
        import numpy as np
        import planecal as pc
        print("calling", flush=True)
        try:
            {call}
        except KeyboardInterrupt:
            print("KeyboardInterrupt", flush=True)
            sys.exit(0)
        except BaseException as e:
            print("other:", type(e).__name__, e, flush=True)
            sys.exit(3)
        print("returned", flush=True)
        sys.exit(4)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "calling"
        time.sleep(SETTLE_S)
        assert child.poll() is None, "the call ended before the signal: make it longer"
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=INTERRUPT_BOUND_S)
        latency = time.monotonic() - sent
    except subprocess.TimeoutExpired:
        child.kill()
        child.communicate()
        pytest.fail(f"SIGINT ignored for {INTERRUPT_BOUND_S} s during `{call}`")
    assert child.returncode == 0 and out.strip() == "KeyboardInterrupt", f"{out}\n{err}"
    print(f"SIGINT → KeyboardInterrupt in {latency:.3f} s: {call}")
    return latency


def test_ctrl_c_stops_a_long_study():
    assert interrupt_latency("pc.run_study(seeds=2000)") < INTERRUPT_BOUND_S


def test_ctrl_c_stops_a_long_ik_that_is_the_first_array_call():
    # Out of reach: every one of the restarts runs to its iteration cap.
    call = "pc.Model.puma560().ik(np.array([5.0, 0.0, 0.0]), restarts=10**8)"
    assert interrupt_latency(call) < INTERRUPT_BOUND_S


# Touches of the capsule test's call: long enough (seconds) that the interrupt, sent after
# INTERRUPT_AFTER_S, lands inside it; short enough for the suite.
CAPSULE_TOUCHES = 3000
INTERRUPT_AFTER_S = 0.3


def test_an_interrupt_pending_when_the_first_array_is_made_is_a_keyboard_interrupt():
    # Issue 16: rust-numpy loads numpy's C API at its first array, which runs Python code
    # (numpy.lib.NumpyVersion); a Ctrl-C that arrived during the call is raised in that code and
    # rust-numpy panicked (PanicException, which `except KeyboardInterrupt` misses). Here the
    # first array of a fresh interpreter is a result (place_touches takes no array), and the
    # interrupt (`_thread.interrupt_main`: what SIGINT does) arrives while the call runs.
    script = textwrap.dedent(
        f"""
        import _thread, sys, threading, time
        import planecal as pc
        model, plane = pc.Model.puma560(), pc.Plane.from_height_and_tilts(0.25, 0.0, 0.0)
        threading.Timer({INTERRUPT_AFTER_S}, _thread.interrupt_main).start()
        returned = False
        try:
            pc.place_touches(model, plane, {CAPSULE_TOUCHES}, seed=1)
            returned = True
            time.sleep(10.0)  # the interrupt lands here if the call was too short
        except KeyboardInterrupt:
            print("call too short" if returned else "KeyboardInterrupt", flush=True)
            sys.exit(0)
        except BaseException as e:
            print("other:", type(e).__name__, e, flush=True)
            sys.exit(3)
        """
    )
    child = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert child.returncode == 0 and child.stdout.startswith("KeyboardInterrupt"), f"{child.stdout}\n{child.stderr}"
    assert "PanicException" not in child.stderr, child.stderr


def test_a_study_that_is_not_interrupted_is_unchanged():
    # The worker thread and its signal polling do not change a result.
    a = pc.run_study(seeds=1, seed=5)
    b = pc.run_study(seeds=1, seed=5)
    # repr: the cells hold NaN (no rejected runs), which == would call different.
    assert repr(a.table) == repr(b.table) and len(a.runs) > 0


def test_interruptible_calls_from_another_thread_give_the_main_threads_results():
    # Off the main thread (which alone runs signal handlers) the calls run without polling.
    import threading

    target = np.array([0.5, 0.1, 0.2])
    on_main = (repr(pc.run_study(seeds=1, seed=5).table), pc.Model.puma560().ik(target, rng_seed=3))
    out = []
    worker = threading.Thread(
        target=lambda: out.append((repr(pc.run_study(seeds=1, seed=5).table), pc.Model.puma560().ik(target, rng_seed=3)))
    )
    worker.start()
    worker.join(timeout=120)
    assert not worker.is_alive() and len(out) == 1
    assert out[0][0] == on_main[0]
    assert (out[0][1] is None and on_main[1] is None) or np.array_equal(out[0][1], on_main[1])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_angle_change": float("nan")},
        {"max_angle_change": -0.1},
        {"max_length_change": float("nan")},
        {"max_length_change": 0.0},
        {"cost_tolerance": float("nan")},
        {"rank_tolerance": float("nan")},
        {"outlier_threshold": float("nan")},
        {"loss": "huber", "k": float("nan")},
        {"loss": "huber", "drop_beyond": float("nan")},
        {"loss": "cauchy", "drop_beyond": -3.0},
        {"drop_beyond": 3.0},
        {"max_iterations": 0},
    ],
)
def test_calibrate_refuses_settings_that_switch_a_guard_off(kwargs):
    m = pc.Model.scara_rrp()
    data = pc.DataSet(3, [pc.Plane.from_height_and_tilts(0.1, 0.0, 0.0)])
    data.add_touches(0, np.array([[0.1, 0.2, 0.05], [0.3, -0.2, 0.05], [-0.4, 0.5, 0.05], [0.6, 0.1, 0.05]]))
    with pytest.raises(pc.DataError, match=next(iter(set(kwargs) - {"loss"}))):
        pc.calibrate(m, data, **kwargs)


@pytest.mark.parametrize("kwargs", [{"min_singular_value": float("nan")}, {"tolerance": float("nan")}, {"tolerance": -1e-9}, {"max_iterations": 0}])
def test_ik_refuses_settings_that_switch_a_test_off(kwargs):
    with pytest.raises(pc.DataError, match=next(iter(kwargs))):
        pc.Model.puma560().ik(np.array([0.5, 0.1, 0.2]), **kwargs)


def test_compensate_refuses_non_finite_targets():
    m = pc.Model.puma560()
    with pytest.raises(pc.DataError, match="target 1"):
        pc.compensate(m, m, np.array([[0.5, 0.1, 0.2], [np.nan, 0.1, 0.2]]))
