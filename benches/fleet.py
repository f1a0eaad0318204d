#!/usr/bin/env python3
"""Many independent calibrations at once: the throughput of ``planecal.calibrate`` called from one
thread, from two Python threads and from two processes.

    python benches/fleet.py                                  # 400 calibrations, 3 rounds
    python benches/fleet.py --count 800 --rounds 5 --json out.json
    RAYON_NUM_THREADS=1 python benches/fleet.py              # planecal's own pool at one thread
    # two installed wheels (say main's and a branch's), alternated round by round in one run:
    python benches/fleet.py --pythons /work/venv-base/bin/python /work/venv-new/bin/python

The problems are those of ``benches/compare_peers.py`` section 2 at 120 touches: a UR5 with its 42
joint-frame parameters moved by up to 1 mm / 0.1°, 4 known planes, joint readings with 50 µrad
noise; problem ``i`` draws its touches with seed ``100_000 + i``. Every problem is built before the
clock starts (in each process, for the process mode), and every calibration must converge.

Modes, each timed as the wall time of all ``--count`` calibrations (after one warm-up
calibration per thread or process):

- ``one thread``: a loop on the calling thread;
- ``2 threads``: two ``threading.Thread`` s, each calibrating half the problems;
- ``2 processes``: two ``multiprocessing`` processes (spawned, not forked: a forked child would
  inherit a thread pool without its threads), each calibrating half, released together by a
  barrier; the wall time runs from the barrier to the last one's end (``time.perf_counter`` is
  the system's monotonic clock, the same in both).

The modes run in turn, ``--rounds`` times; the figures are the median throughput of each mode
and the ratios to one thread (with their range over the rounds). Two cores are needed for
ratios near 2; the load average is printed at start and end.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

TOUCHES = 120
FIRST_SEED = 100_000
MODES = ("one thread", "2 threads", "2 processes")


def problems(pc, indices):
    """The nominal model and the data sets of problems ``indices``."""
    # Imported here, so that the driver (``--pythons``) runs under any interpreter.
    import compare_peers as peers  # the UR5, its planes and the touch placement
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        nominal, actual = peers.planecal_models(pc, tmp)
    pls = peers.planes(pc)
    out = []
    for i in indices:
        rng = np.random.default_rng(FIRST_SEED + i)
        q, idx = peers.touches_on_planes(actual, pls, TOUCHES, rng)
        q = peers.noisy(rng, q)
        data = pc.DataSet(6, pls)
        for s in range(len(pls)):
            data.add_touches(s, q[idx == s])
        out.append(data)
    return nominal, out


def calibrate_all(pc, nominal, datasets):
    for data in datasets:
        cal = pc.calibrate(nominal, data)
        if not cal.is_calibration:
            raise SystemExit(f"a fleet calibration did not converge: {cal.termination}")


def one_thread(pc, nominal, datasets):
    calibrate_all(pc, nominal, datasets[:1])
    t = time.perf_counter()
    calibrate_all(pc, nominal, datasets)
    return time.perf_counter() - t


def two_threads(pc, nominal, datasets):
    halves = [datasets[0::2], datasets[1::2]]
    calibrate_all(pc, nominal, datasets[:2])
    errors = []

    def work(half):
        try:
            calibrate_all(pc, nominal, half)
        except BaseException as e:  # noqa: BLE001  (reported by the caller)
            errors.append(e)

    threads = [threading.Thread(target=work, args=(h,)) for h in halves]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    elapsed = time.perf_counter() - t
    if errors:
        raise errors[0]
    return elapsed


def process_worker(indices, barrier, results):
    import planecal as pc

    nominal, datasets = problems(pc, indices)
    calibrate_all(pc, nominal, datasets[:1])
    barrier.wait()
    t = time.perf_counter()
    calibrate_all(pc, nominal, datasets)
    results.put((t, time.perf_counter()))


def two_processes(count):
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    halves = [list(range(0, count, 2)), list(range(1, count, 2))]
    procs = [ctx.Process(target=process_worker, args=(h, barrier, results)) for h in halves]
    for p in procs:
        p.start()
    spans = [results.get() for _ in procs]
    for p in procs:
        p.join()
        if p.exitcode != 0:
            raise SystemExit(f"a fleet process failed (exit code {p.exitcode})")
    return max(e for _, e in spans) - min(s for s, _ in spans)


def load_avg():
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def run(args):
    import planecal as pc

    nominal, datasets = problems(pc, range(args.count))
    print(f"planecal {getattr(pc, '__version__', '?')} from {pathlib.Path(pc.__file__).parent}")
    print(f"{args.count} UR5 calibrations of {TOUCHES} touches on 4 planes; RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'unset')}; load average {load_avg()}")
    times = {m: [] for m in MODES}
    for r in range(args.rounds):
        times["one thread"].append(one_thread(pc, nominal, datasets))
        times["2 threads"].append(two_threads(pc, nominal, datasets))
        times["2 processes"].append(two_processes(args.count))
        print(f"  round {r + 1}: " + ", ".join(f"{m} {times[m][-1] * 1e3:.1f} ms" for m in MODES), flush=True)
    out = {"count": args.count, "times_s": times, "load_avg_end": load_avg()}
    report(out)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(out, indent=2))
    return out


def report(out, label=""):
    times, count = out["times_s"], out["count"]
    base = times["one thread"]
    for m in MODES:
        rate = count / statistics.median(times[m])
        ratios = [b / t for b, t in zip(base, times[m])]
        extra = "" if m == "one thread" else f", {statistics.median(ratios):.2f}× one thread (rounds {min(ratios):.2f}–{max(ratios):.2f}×)"
        print(f"  {label}{m:<12} {rate:8.0f} calibrations/s{extra}")


def drive(args):
    """Runs this script under each of ``args.pythons`` in turn, ``args.rounds`` times, one round each."""
    results = {py: [] for py in args.pythons}
    for r in range(args.rounds):
        for py in args.pythons:
            with tempfile.NamedTemporaryFile(suffix=".json") as f:
                cmd = [py, __file__, "--count", str(args.count), "--rounds", "1", "--json", f.name]
                print(f"round {r + 1}: {py}", flush=True)
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
                results[py].append(json.loads(pathlib.Path(f.name).read_text()))
    print(f"\n{args.count} calibrations per mode, {args.rounds} alternated rounds; load average {load_avg()}")
    summary = {}
    for py, runs in results.items():
        merged = {"count": args.count, "times_s": {m: [run["times_s"][m][0] for run in runs] for m in MODES}}
        print(py)
        report(merged, "  ")
        summary[py] = merged
    first, *rest = args.pythons
    for py in rest:
        for m in MODES:
            ratios = [a / b for a, b in zip(summary[first]["times_s"][m], summary[py]["times_s"][m])]
            print(f"  {m:<12} {py} against {first}: {statistics.median(ratios):.2f}× the throughput (rounds {min(ratios):.2f}–{max(ratios):.2f}×)")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(summary, indent=2))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=400, help="calibrations per mode (default 400)")
    ap.add_argument("--rounds", type=int, default=3, help="times each mode runs (default 3)")
    ap.add_argument("--json", help="also write the times as JSON")
    ap.add_argument("--pythons", nargs="+", help="run under each of these interpreters, alternated round by round")
    args = ap.parse_args()
    if args.count < 2:
        ap.error("--count must be at least 2 (one problem per thread)")
    if args.pythons:
        drive(args)
    else:
        run(args)


if __name__ == "__main__":
    main()
