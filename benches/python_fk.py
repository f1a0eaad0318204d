#!/usr/bin/env python3
"""Batched forward kinematics of the PUMA 560 from Python, through the planecal bindings.

    python benches/python_fk.py [--n 100000] [--repeats 7]

Times ``Model.fk`` (tool points), ``Model.fk_pose`` (4 × 4 poses) and ``Model.point_jacobian``
(3 × 40 parameter Jacobians) on N random configurations within the joint limits, and a
one-configuration ``fk`` call (the per-call overhead of the binding). Prints the median of
several runs, total and per configuration.

The batched calls run in parallel (rayon, one thread per core; set RAYON_NUM_THREADS=1 for a
single-thread figure). For comparison the script prints the Rust figures of
``cargo bench -p planecal-core --bench jacobian`` (one checked ``tool_point`` /
``point_jacobian_into`` call per iteration, single thread) when criterion's results are found
under ``target/criterion`` (run that bench first; ``-- --quick`` is enough).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import time

import numpy as np

import planecal as pc

ROOT = pathlib.Path(__file__).resolve().parents[1]


def median_time(f, repeats: int) -> float:
    f()  # warm-up (thread pool start, page faults)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def criterion_ns(function: str):
    path = ROOT / "target" / "criterion" / "puma560_per_touch" / function / "new" / "estimates.json"
    try:
        return json.loads(path.read_text())["median"]["point_estimate"], path
    except (OSError, KeyError, ValueError):
        return None, path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000, help="configurations per batch (default 1e5)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs; the median is reported (default 7)")
    args = ap.parse_args()

    model = pc.Model.puma560()
    lim = model.joint_limits
    q = np.random.default_rng(560).uniform(lim[:, 0], lim[:, 1], size=(args.n, model.n_joints))
    threads = os.environ.get("RAYON_NUM_THREADS") or f"{os.cpu_count()} (all cores)"
    print(f"planecal {pc.__version__}, numpy {np.__version__}; N = {args.n} PUMA 560 configurations, "
          f"median of {args.repeats} runs, rayon threads: {threads}")

    rows = [
        ("fk  (N, 3)", lambda: model.fk(q)),
        ("fk_pose (N, 4, 4)", lambda: model.fk_pose(q)),
        (f"point_jacobian (N, 3, {model.n_params})", lambda: model.point_jacobian(q)),
    ]
    for name, f in rows:
        t = median_time(f, args.repeats)
        print(f"  {name:<30} {t * 1e3:9.2f} ms   {t / args.n * 1e9:8.1f} ns/config")

    one = q[0].copy()
    k = 20_000
    t = median_time(lambda: [model.fk(one) for _ in range(k)], max(3, args.repeats // 2)) / k
    print(f"  {'fk one configuration (3,)':<30} {t * 1e6:9.2f} µs/call (binding overhead included)")

    print("Rust (cargo bench -p planecal-core --bench jacobian, single thread, per call):")
    for function, label in [("tool_point", "tool_point"), (f"point_jacobian_into_all_{model.n_params}_params", "point_jacobian_into")]:
        ns, path = criterion_ns(function)
        if ns is None:
            print(f"  {label:<30} (no criterion result at {path.relative_to(ROOT)}; run the bench first)")
        else:
            print(f"  {label:<30} {ns:9.1f} ns/config")


if __name__ == "__main__":
    main()
