"""planecal.plan and friends: the Plan result, its touch program, the pool for an outside
optimiser, layout ranking, bad input, and the convex D-optimal comparison (a small run of
benches/plan_vs_cvxpy.py, so it cannot rot)."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

import planecal as pc

DEG = np.pi / 180.0
NAMES = ["I", "II", "III"]
# Small enough for a test: the study's PUMA, 30 touches from 40 candidates per plane.
SMALL = dict(budget=30, pool=40, task_samples=40, restarts=0, seed=3)


def setup(tilt: float = 10.0) -> list[pc.Plane]:
    """The study's set-up I (tilt 10°), II (20°) or IV (0°: all planes parallel)."""
    return [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, tilt * DEG, 0.0),
        pc.Plane.from_height_and_tilts(0.5, -tilt * DEG, tilt / 2 * DEG),
    ]


@pytest.fixture(scope="module")
def puma() -> pc.Model:
    return pc.Model.puma560()


@pytest.fixture(scope="module")
def small_plan(puma) -> pc.Plan:
    return pc.plan(puma, setup(), NAMES, **SMALL)


def test_plan_result(puma, small_plan):
    p = small_plan
    assert p.joints.shape == (30, 6)
    assert len(p.touch_planes) == 30 and set(p.touch_planes) <= {0, 1, 2}
    assert p.plane_names == NAMES
    np.testing.assert_allclose(np.linalg.norm(p.approach, axis=1), 1.0, atol=1e-12)
    assert 0 < p.predicted["mean"] <= p.predicted["p95"]
    assert p.predicted["mean"] < p.random["mean"]
    assert p.pool_size + p.rejected == 3 * SMALL["pool"]
    assert p.rank == len(p.identifiable)
    d = p.to_dict()
    json.dumps(d)
    assert len(d["touches"]) == 30 and d["predicted"] == p.predicted
    assert p["rank"] == p.rank
    assert repr(p).startswith("Plan(identifiable=[")
    assert isinstance(p.observability, pc.ObservabilityReport)
    assert p.data_set().n_touches == 30


def test_plan_is_deterministic(puma, small_plan):
    again = pc.plan(puma, setup(), NAMES, **SMALL)
    np.testing.assert_array_equal(again.joints, small_plan.joints)


def test_predicted_accuracy_is_the_plans(puma, small_plan):
    a = pc.predicted_accuracy(puma, small_plan.data_set(), task_samples=SMALL["task_samples"], seed=SMALL["seed"])
    assert a["mean"] == pytest.approx(small_plan.predicted["mean"], rel=1e-9)
    assert a["p95"] == pytest.approx(small_plan.predicted["p95"], rel=1e-9)


def test_program_file_in_the_controllers_conventions(puma, small_plan, tmp_path):
    conventions = pc.JointConventions(puma, {"link2": {"sign": -1}, "link3": {"offset": 90.0}})
    path = tmp_path / "program.csv"
    small_plan.write_program(path, conventions, angle="rad", length="m")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# planecal touch program: 30 targets")
    units = next(l for l in lines if l.startswith("# units:"))
    assert units == "# units: angle=rad, length=m"
    rows = list(csv.DictReader(l for l in lines if not l.startswith("#")))
    assert [int(r["target"]) for r in rows] == list(range(1, 31))
    assert [r["plane"] for r in rows] == [NAMES[i] for i in small_plan.touch_planes]
    logged = np.array([[float(r[f"link{j}"]) for j in range(1, 7)] for r in rows])
    np.testing.assert_allclose(conventions.apply(logged), small_plan.joints, rtol=0, atol=1e-12)
    assert not np.allclose(logged, small_plan.joints)
    approach = np.array([[float(r[f"approach_{a}"]) for a in "xyz"] for r in rows])
    np.testing.assert_array_equal(approach, small_plan.approach)


def test_plan_pool_rows_give_the_information(puma, small_plan):
    pool = pc.plan_pool(puma, setup(), NAMES, pool=SMALL["pool"], seed=SMALL["seed"])
    n = small_plan.pool_size
    assert pool["joints"].shape == (n, 6) and pool["approach"].shape == (n, 3) and len(pool["planes"]) == n
    assert pool["rows"].shape == (n, len(pool["identifiable"]))
    assert pool["identifiable"] == small_plan.identifiable
    # Every planned touch is a candidate of the same pool.
    candidates = {tuple(q) for q in pool["joints"]}
    assert all(tuple(q) in candidates for q in small_plan.joints)


def test_plan_layouts_rejects_parallel_planes(puma):
    ranks = pc.plan_layouts(puma, [("IV", setup(0.0)), ("I", setup(10.0)), ("II", setup(20.0))], NAMES, **SMALL)
    assert [r["name"] for r in ranks][:2] == ["II", "I"]
    assert ranks[-1]["name"] == "IV" and ranks[-1]["rejected"]
    assert isinstance(ranks[0]["plan"], pc.Plan) and ranks[0]["rejected"] is None


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(budget=5), "budget"),
        (dict(criterion="e_optimal"), "criterion"),
        (dict(noise=-1.0), "noise"),
        (dict(task_samples=10, task_points=[[0.5, 0.0, 0.5]]), "at most one"),
        (dict(task_joints=np.zeros((2, 5))), "task_joints"),
    ],
)
def test_bad_options_name_the_option(puma, kwargs, words):
    options = {**SMALL, **kwargs}
    with pytest.raises(pc.DataError, match=words):
        pc.plan(puma, setup(), NAMES, **options)


def test_convex_comparison_small():
    """A small run of benches/plan_vs_cvxpy.py: planecal's predicted error equal or lower."""
    pytest.importorskip("cvxpy")
    script = Path(__file__).resolve().parents[3] / "benches" / "plan_vs_cvxpy.py"
    spec = importlib.util.spec_from_file_location("plan_vs_cvxpy", script)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows = bench.run(pool=60, budget=40, task_samples=60, restarts=1)
    print(bench.table(rows))
    convex = next(r for r in rows if r["method"].startswith("convex"))
    planecal = next(r for r in rows if r["method"].endswith("i_optimal"))
    assert planecal["mean"] <= convex["mean"]
