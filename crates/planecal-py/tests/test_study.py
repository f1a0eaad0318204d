"""The reference study and scenario files through the bindings (short runs)."""

from __future__ import annotations

import math

import pytest

import planecal as pc
from conftest import paper_study_with_repetitions


def test_paper_study_with_one_seed():
    calls = []
    r = pc.run_study("paper", seeds=1, progress=lambda done, total: calls.append((done, total)))
    assert r.scenario == "paper" and r.repetitions == 1
    # One style for results: read-only attributes, to_dict(), the old dict keys still read.
    assert isinstance(r, pc.StudyReport) and same(r["table"], r.table)
    as_dict = r.to_dict()
    assert list(as_dict) == ["scenario", "repetitions", "seed", "table", "figure", "runs", "paper"]
    assert same(as_dict["runs"], r.runs) and repr(r).startswith("StudyReport(scenario=\"paper\", repetitions=1")
    n_setups = len({c["setup"] for c in r.table})
    assert calls and calls[-1] == (n_setups, n_setups)
    assert sorted(d for d, _ in calls) == list(range(1, n_setups + 1))
    cell = next(c for c in r.table if c["setup"] == "I" and c["noise"] == "I")
    assert cell["runs"] == 1 and cell["unknowns"] == 24 and cell["rank"] == 23
    if cell["calibrated"]:
        assert cell["mean_error"] < cell["uncalibrated_mean"]
    else:
        assert math.isnan(cell["mean_error"])
    assert r.figure and all(c["setup"] == "I" for c in r.figure)
    assert {x["status"] for x in r.runs} <= {"converged", "rank_deficient", "diverged", "iteration_cap"}
    assert r.paper["table4_mm"]["I"] > 0
    # Deterministic for a seed.
    again = pc.run_study("paper", seeds=1)
    assert same(again.table, r.table) and same(again.runs, r.runs)


def same(a, b):
    """Lists of dicts equal, NaN equal to NaN."""
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return len(a) == len(b) and all(d.keys() == e.keys() and all(eq(d[k], e[k]) for k in d) for d, e in zip(a, b))


def test_seed_override_changes_the_draws():
    a = pc.run_study(seeds=1, seed=1)
    b = pc.run_study(seeds=1, seed=2)
    assert a.seed == 1 and b.seed == 2
    assert [x["uncalibrated_mean"] for x in a.runs] != [x["uncalibrated_mean"] for x in b.runs]


def test_run_scenario_from_file(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(paper_study_with_repetitions(2))
    r = pc.run_scenario(path)
    assert r.repetitions == 2
    assert all(c["runs"] == 2 for c in r.table)
    assert pc.run_scenario(str(path), seeds=1).repetitions == 1


def test_errors():
    with pytest.raises(pc.DataError, match="unknown study"):
        pc.run_study("nope")
    with pytest.raises(pc.DataError, match="at least 1"):
        pc.run_study(seeds=0)

    def boom(done, total):
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        pc.run_study(seeds=1, progress=boom)
