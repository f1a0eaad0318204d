"""Model selection and compensation from Python: thin calls into planecal-core."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planecal as pc

from conftest import DEG, three_planes



def test_select_model_chooses_a_set_and_the_guard_fires_for_a_nominal_robot():
    nominal = pc.Model.puma560()
    actual = pc.perturb(nominal, 1e-3, 0.1 * DEG, seed=4)
    report, cal = pc.select_model(nominal, three_planes(actual), folds=5)
    chosen = report.scores[report.chosen]
    assert chosen["candidate"]["name"] == "full" and report.guard is None, report.explanation
    assert cal.is_calibration and report.predicted["rms_std"] < report.predicted["rms_correction"]
    # One style for results: read-only attributes, to_dict() for JSON, the old dict keys.
    assert isinstance(report, pc.Selection) and report["chosen"] == report.chosen
    assert json.loads(json.dumps(report.to_dict())) == report.to_dict()
    assert report.to_dict()["scores"] == report.scores and repr(report).startswith("Selection(folds={")
    with pytest.raises(AttributeError):
        report.chosen = 0

    report, _ = pc.select_model(nominal, three_planes(nominal, seed=7), holdout="lopo")
    assert report.guard is not None, report.explanation


def test_select_model_holds_out_poses_and_reports_the_votes():
    nominal = pc.Model.puma560()
    actual = pc.perturb(nominal, 1e-3, 0.1 * DEG, seed=4)
    data = three_planes(actual)
    # Pairs of touches share a pose label; some touches have none (a pose of their own).
    poses = [f"p{i // 2}" if i % 5 else None for i in range(data.n_touches)]
    report, _ = pc.select_model(nominal, data, folds=5, touch_poses=poses)
    assert report.guard is None, report.explanation
    schemes = [v["holdout"]["type"] for v in report.votes]
    assert schemes == ["k_fold", "leave_one_plane_out"], report.votes
    try:
        pc.select_model(nominal, data, folds=5, touch_poses=poses[:-1])
    except ValueError as e:
        assert "pose labels" in str(e)
    else:
        raise AssertionError("a pose list of the wrong length was accepted")


def test_compensate_round_trip_and_unreachable_targets():
    nominal = pc.Model.puma560()
    q, x = pc.place_touches(nominal, pc.Plane.from_height_and_tilts(0.25, 0.0, 0.0), 5, seed=3, roughness=0.0)
    axes = nominal.fk_pose(q)[:, :3, 2]
    targets = np.vstack([x, [[3.0, 0.0, 0.5]]])
    out = pc.compensate(nominal, nominal, targets, np.vstack([axes, [[0.0, 0.0, -1.0]]]), home=q[0])
    np.testing.assert_allclose(out.corrected_points[:5], x, atol=1e-9)
    assert out.problems[:5] == [None] * 5
    assert out.problems[5] is not None and np.isnan(out.joints[5]).all()
    assert isinstance(out, pc.Compensation) and out["residual"] is not None
    d = out.to_dict()
    assert list(d) == ["joints", "nominal_joints", "corrected_points", "corrected_axes", "residual", "problems"]
    assert isinstance(d["joints"], list) and d["joints"][0] == out.joints[0].tolist()
    assert repr(out) == "Compensation(targets=6, not_compensated=1)"


def test_select_model_fits_with_the_given_fit_options():
    # Issue 17: select_model used FitOptions::default() whatever the caller wanted.
    nominal = pc.Model.puma560()
    actual = pc.perturb(nominal, 1e-3, 0.1 * DEG, seed=4)
    data = three_planes(actual)
    _, cal = pc.select_model(nominal, data, folds=5, rank_tolerance=1e-6, scaling="unit_columns")
    assert cal.observability.rank_tolerance == 1e-6
    assert cal.observability.scaling == "unit_columns"
    with pytest.raises(pc.DataError, match="robust loss"):
        pc.select_model(nominal, data, folds=5, drop_beyond=3.0)
    _, robust = pc.select_model(nominal, data, folds=5, loss="huber", max_iterations=50)
    assert robust.is_calibration
