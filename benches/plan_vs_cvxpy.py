#!/usr/bin/env python3
"""Planning vs a convex D-optimal design (FIGAROH's method) on the same candidate pool.

    python benches/plan_vs_cvxpy.py                      # the figure of docs/benchmarks.md
    python benches/plan_vs_cvxpy.py --pool 100 --budget 40 --task-samples 100   # quick

Set-up (one venv)::

    python -m venv /tmp/bench-venv
    /tmp/bench-venv/bin/pip install ./crates/planecal-py cvxpy
    /tmp/bench-venv/bin/python benches/plan_vs_cvxpy.py

The PUMA 560 of the study on the planes of set-up I (known planes, the study's 24 parameters).
``planecal.plan_pool`` draws the candidate pool (``--pool`` per plane) and gives each
candidate's information row ``aᵢ`` on the pool's identifiable set, divided by the touch's own
standard deviation (joint noise through the touch's Jacobian, plate roughness), so that the
information of a selection S is ``Σ_{i∈S} aᵢaᵢᵀ``. Then:

- **convex D-optimal** (FIGAROH's pose selection): maximise ``log det Σ wᵢ aᵢaᵢᵀ`` subject to
  ``Σ wᵢ = budget`` and ``0 ≤ wᵢ ≤ 1`` with cvxpy, then round: the ``budget`` largest weights.
  The columns of the rows are scaled to unit norm first (it changes the determinant by a
  constant factor only, so the optimum is the same; it keeps the solver well conditioned).
- **planecal** ``plan`` with the same pool options and seed (so the same pool), I-optimal (its
  default: the mean predicted tool-point error over the task region) and D-optimal (its
  exchange algorithm on the same criterion as the convex relaxation).

Both selections are judged by the same prediction, ``planecal.predicted_accuracy`` (the 1σ
tool-point error over the task region — ``--task-samples`` configurations drawn from the joint
limits with the plan's seed — mean and 95th percentile), and by ``log det`` of their information
on the unit-scaled columns. Times are wall times of one run; the pool's time is shared by every
method and listed on its own.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import planecal as pc

DEG = np.pi / 180.0


def setup_i() -> tuple[list[pc.Plane], list[str]]:
    """The study's set-up I: three known planes, 10° tilts."""
    planes = [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, 10 * DEG, 0.0),
        pc.Plane.from_height_and_tilts(0.5, -10 * DEG, 5 * DEG),
    ]
    return planes, ["I", "II", "III"]


def log_det(rows: np.ndarray, selection: np.ndarray) -> float:
    """log det of the information of `selection` on `rows` (columns already scaled)."""
    sign, value = np.linalg.slogdet(rows[selection].T @ rows[selection])
    return float(value) if sign > 0 else float("-inf")


def convex_d_optimal(rows: np.ndarray, budget: int) -> tuple[np.ndarray, str]:
    """FIGAROH's method: the relaxed D-optimal weights by cvxpy, rounded to the `budget` largest;
    and the name of the solver cvxpy chose."""
    import cvxpy as cp

    n = rows.shape[0]
    w = cp.Variable(n)
    information = rows.T @ cp.multiply(cp.reshape(w, (n, 1), order="C"), rows)
    problem = cp.Problem(
        cp.Maximize(cp.log_det((information + information.T) / 2)),
        [cp.sum(w) == budget, w >= 0, w <= 1],
    )
    problem.solve()
    if w.value is None:
        raise RuntimeError(f"cvxpy did not solve the relaxation: {problem.status}")
    return np.sort(np.argsort(-w.value)[:budget]), problem.solver_stats.solver_name


def data_of(model: pc.Model, planes, names, pool: dict, selection: np.ndarray) -> pc.DataSet:
    """The selected pool candidates as a data set (joint targets as readings)."""
    data = pc.DataSet(model.n_joints, planes, names=names)
    plane_of = np.asarray(pool["planes"])
    for s in range(len(planes)):
        chosen = selection[plane_of[selection] == s]
        if len(chosen):
            data.add_touches(s, pool["joints"][chosen])
    return data


def run(pool: int = 400, budget: int = 60, task_samples: int = 400, seed: int = 0, restarts: int = 4) -> list[dict]:
    """The comparison's rows: method, predicted mean and p95 (m), log det, seconds."""
    model = pc.Model.puma560()
    planes, names = setup_i()
    common = dict(pool=pool, seed=seed)
    judge = dict(task_samples=task_samples, seed=seed)

    start = time.perf_counter()
    candidates = pc.plan_pool(model, planes, names, **common)
    pool_time = time.perf_counter() - start
    rows = np.asarray(candidates["rows"])
    scaled = rows / np.linalg.norm(rows, axis=0)

    out = []

    def record(method: str, selection: np.ndarray, data: pc.DataSet, seconds: float) -> None:
        accuracy = pc.predicted_accuracy(model, data, **judge)
        out.append(
            dict(
                method=method,
                mean=accuracy["mean"],
                p95=accuracy["p95"],
                log_det=log_det(scaled, selection),
                seconds=seconds,
            )
        )

    start = time.perf_counter()
    convex, solver = convex_d_optimal(scaled, budget)
    record(f"convex D-optimal (cvxpy/{solver})", convex, data_of(model, planes, names, candidates, convex),
           time.perf_counter() - start)

    for criterion in ("d_optimal", "i_optimal"):
        start = time.perf_counter()
        plan = pc.plan(model, planes, names, budget=budget, criterion=criterion, task_samples=task_samples,
                       restarts=restarts, **common)
        seconds = time.perf_counter() - start
        selection = selection_in_pool(candidates, plan)
        record(f"planecal plan, {criterion}", selection, plan.data_set(), seconds)
    out.append(dict(method="pool (shared by all)", mean=None, p95=None, log_det=None, seconds=pool_time))
    return out


def selection_in_pool(candidates: dict, plan: pc.Plan) -> np.ndarray:
    """Indices into the pool of a plan's touches (the same pool: same options and seed)."""
    index = {tuple(q): i for i, q in enumerate(np.asarray(candidates["joints"]))}
    return np.sort(np.array([index[tuple(q)] for q in plan.joints]))


def table(rows: list[dict]) -> str:
    lines = [f"{'method':<36} {'mean µm':>9} {'p95 µm':>9} {'log det':>9} {'time s':>8}"]
    for r in rows:
        um = lambda v: f"{v * 1e6:9.2f}" if v is not None else f"{'':>9}"
        ld = f"{r['log_det']:9.2f}" if r["log_det"] is not None else f"{'':>9}"
        lines.append(f"{r['method']:<36} {um(r['mean'])} {um(r['p95'])} {ld} {r['seconds']:8.2f}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pool", type=int, default=400, help="candidates drawn per plane (default 400)")
    parser.add_argument("--budget", type=int, default=60, help="touches to select (default 60)")
    parser.add_argument("--task-samples", type=int, default=400, help="task configurations (default 400)")
    parser.add_argument("--restarts", type=int, default=4, help="planecal exchange restarts (default 4)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        import cvxpy
    except ImportError:
        print("cvxpy is not installed: pip install cvxpy", file=sys.stderr)
        return 2
    print(f"PUMA 560, set-up I, pool {args.pool}/plane, budget {args.budget}, {args.task_samples} task "
          f"configurations, seed {args.seed}; planecal {pc.__version__}, cvxpy {cvxpy.__version__}")
    print(table(run(args.pool, args.budget, args.task_samples, args.seed, args.restarts)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
