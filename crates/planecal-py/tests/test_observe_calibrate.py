"""Observability and calibration through the bindings, on simulated data."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planecal as pc

DEG = np.pi / 180


def setup_i():
    return [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, 10 * DEG, 0.0),
        pc.Plane.from_height_and_tilts(0.5, -10 * DEG, 5 * DEG),
    ]


def touches(actual, planes, n=40, seed=0, roughness=0.0):
    data = pc.DataSet(actual.n_joints, planes, names=["I", "II", "III"][: len(planes)])
    for i, p in enumerate(planes):
        q, x = pc.place_touches(actual, p, n, seed=seed + i, roughness=roughness)
        assert q.shape == (n, actual.n_joints) and x.shape == (n, 3)
        np.testing.assert_allclose(p.signed_distance(x), 0.0, atol=roughness + 1e-12)
        # The placed joints put the actual robot's tool on the plane.
        np.testing.assert_allclose(actual.fk(q), x, atol=1e-9)
        data.add_touches(i, q)
    return data


def test_scara_on_one_vertical_plane_loses_link3_d(scara):
    # A vertical plane cannot see the prismatic joint's vertical motion.
    plane = pc.Plane([1.0, 0.0, 0.0], -0.45)
    q, _ = pc.place_touches(scara, plane, 20, patch=(0.3, 0.2), seed=1)
    data = pc.DataSet(3, [plane], names=["wall"])
    data.add_touches("wall", q)
    r = pc.observe(scara, data)
    assert r.columns == ["link1.theta", "link2.theta", "link3.d"]
    assert r.rank == 2 and sorted(r.identifiable) == ["link1.theta", "link2.theta"]
    assert [l["parameter"] for l in r.lost] == ["link3.d"]
    lost = r.lost[0]
    assert lost["kind"] == "unobservable"
    assert set(lost["combination"]) == {"link3.d"}
    assert lost["tool_motion"] > 1e-3
    assert r.has_unobservable and not r.full_rank
    assert r.singular_values.shape == (3,)
    assert r.singular_values[2] < 1e-8 * r.singular_values[0]
    checks = {c["name"]: c["passed"] for c in r.checks}
    assert checks["normals_independent"] is False
    assert "link3.d" in r.summary() and "link3.d" in str(r)
    assert set(r.indices) == {"o1", "o2", "o3", "o4", "o5"}
    assert json.loads(r.to_json())["rank"] == 2
    # Calibrating on that data is honest about it.
    cal = pc.calibrate(scara, data)
    assert cal.termination == "rank_deficient" and not cal.is_calibration
    assert "link3.d" in cal.reason


def test_scara_on_a_horizontal_plane_keeps_link3_d(scara, rng):
    plane = pc.Plane([0.0, 0.0, 1.0], -0.2)
    data = pc.DataSet(3, [plane])
    # Observability depends on the readings only: any readings within the limits will do.
    lim = scara.joint_limits
    data.add_touches(0, rng.uniform(lim[:, 0], lim[:, 1], size=(30, 3)))
    r = pc.observe(scara, data)
    assert r.identifiable == ["link3.d"]
    assert {l["parameter"] for l in r.lost} == {"link1.theta", "link2.theta"}
    assert pc.observe(scara, data, scaling="unit").scaling == "unit_columns"  # "unit": the old spelling


def test_observe_prefer_and_tolerance(puma):
    data = touches(puma, setup_i(), n=20)
    r = pc.observe(puma, data)
    assert r.rank == 23 and len(r.columns) == 24
    assert [l["parameter"] for l in r.lost] == ["link1.theta"] and r.lost[0]["kind"] == "redundant"
    r2 = pc.observe(puma, data, prefer=["link1.theta"])
    assert "link1.theta" in r2.identifiable and "link1.theta" not in [l["parameter"] for l in r2.lost]
    with pytest.raises(pc.ModelError, match="unknown parameter"):
        pc.observe(puma, data, prefer=["link9.theta"])
    with pytest.raises(pc.DataError, match="rank tolerance"):
        pc.observe(puma, data, rank_tolerance=2.0)
    with pytest.raises(pc.DataError, match="scaling"):
        pc.observe(puma, data, scaling="mm")


def test_calibrate_perturbed_puma_from_simulated_touches(puma):
    actual = pc.perturb(puma, 1e-3, 0.1 * DEG, seed=3)
    assert actual != puma
    diff = {n: actual.value(n) - puma.value(n) for n in puma.parameter_names}
    assert all(abs(diff[n]) <= 1e-3 + 1e-15 for n in puma.free if n.endswith((".a", ".d")))
    assert all(diff[n] == 0 for n in puma.parameter_names if n not in puma.free)

    data = touches(actual, setup_i(), n=40, seed=10)
    cal = pc.calibrate(puma, data)
    assert cal.termination == "converged" and cal.is_calibration, cal.reason
    assert len(cal.estimated) == 23 and list(cal.fixed) == ["link1.theta"]
    assert "redundant" in cal.fixed["link1.theta"]
    before = {r["name"]: r["rms"] for r in cal.residuals_before}
    after = {r["name"]: r["rms"] for r in cal.residuals_after}
    assert set(before) == {"I", "II", "III"}
    assert all(before[k] > 1e-5 for k in before) and all(after[k] < 1e-9 for k in after)
    assert cal.iterations >= 1 and cal.cost_history.ndim == 1
    assert np.all(np.diff(cal.cost_history) <= 0)

    # Verification on a plane the fit never saw.
    qv, xv = pc.place_touches(actual, pc.Plane.from_height_and_tilts(0.2, 5 * DEG, 0.0), 30, seed=99, roughness=0.0)
    err_after = np.linalg.norm(cal.model.fk(qv) - xv, axis=1)
    err_before = np.linalg.norm(puma.fk(qv) - xv, axis=1)
    assert err_before.mean() > 1e-3
    assert err_after.max() < 1e-5

    # Values, uncertainty, prediction.
    assert cal.values["link2.a"] == pytest.approx(cal.model.value("link2.a"), abs=0)
    k = len(cal.covariance_names)
    assert k == 23 and cal.covariance.shape == (k, k)
    np.testing.assert_allclose(cal.covariance, cal.covariance.T, rtol=1e-10, atol=1e-30)
    assert set(cal.std_dev) == set(cal.covariance_names)
    assert cal.sigma is not None and cal.sigma < 1e-9
    assert cal.predicted_point_covariance(qv[0]).shape == (3, 3)
    assert cal.predicted_point_covariance(qv).shape == (30, 3, 3)
    assert cal.observability.rank == 23
    assert len(cal.planes) == 3 and cal.plane_names == ["I", "II", "III"]
    assert json.loads(cal.to_json())["termination"]["status"] == "converged"
    assert "converged" in repr(cal)
    # to_dict(): the JSON form as plain Python types, built without JSON text.
    assert cal.to_dict() == json.loads(cal.to_json())
    assert cal.observability.to_dict() == json.loads(cal.observability.to_json())


def test_calibrate_with_noise_and_robust_loss(puma, rng):
    actual = pc.perturb(puma, 1e-3, 0.1 * DEG, seed=5)
    data = touches(actual, setup_i(), n=40, seed=20, roughness=10e-6)
    # Corrupt three touches of plane I by a large joint-2 error (a mis-read touch).
    idx, q = data.touches()
    bad = [3, 17, 29]
    q = q.copy()
    q[bad, 1] += 5e-3
    noisy = pc.DataSet(6, data.planes, names=data.plane_names)
    for s in range(3):
        noisy.add_touches(s, q[idx == s])
    plain = pc.calibrate(puma, noisy)
    robust = pc.calibrate(puma, noisy, loss="huber", drop_beyond=5.0)
    assert robust.is_calibration, robust.reason
    flagged = {o["touch"] for o in robust.outliers}
    assert set(bad) <= flagged
    assert all(o["dropped"] for o in robust.outliers if o["touch"] in bad)
    qv, xv = pc.place_touches(actual, pc.Plane.from_height_and_tilts(0.2, 5 * DEG, 0.0), 30, seed=7, roughness=0.0)
    e_plain = np.linalg.norm(plain.model.fk(qv) - xv, axis=1).mean()
    e_robust = np.linalg.norm(robust.model.fk(qv) - xv, axis=1).mean()
    assert e_robust < e_plain
    assert e_robust < 2e-4
    cauchy = pc.calibrate(puma, noisy, loss="cauchy", k=2.0)
    assert cauchy.termination in {"converged", "rank_deficient", "diverged", "iteration_cap"}


def test_calibrate_with_estimated_planes_and_points(puma):
    actual = pc.perturb(puma, 1e-3, 0.1 * DEG, seed=8)
    planes = setup_i()
    data = pc.DataSet(6, planes, names=["I", "II", "III"], estimated=[False, True, True])
    for i, p in enumerate(planes):
        q, _ = pc.place_touches(actual, p, 40, seed=30 + i, roughness=0.0)
        data.add_touches(i, q)
    r = pc.observe(puma, data)
    assert "II.tilt_u" in r.columns and "III.d" in r.columns
    # A few point measurements as well (a laser tracker, say).
    qp, xp = pc.place_touches(actual, pc.Plane.from_height_and_tilts(0.1, 0.0, 0.0), 5, seed=40, roughness=0.0)
    data.add_points(qp, xp)
    cal = pc.calibrate(puma, data)
    assert cal.termination in {"converged", "rank_deficient"}
    assert [s["name"] for s in cal.residuals_after] == ["I", "II", "III", "points"]


def test_calibrate_rejects_bad_options(puma):
    data = touches(puma, setup_i(), n=10)
    with pytest.raises(pc.DataError, match="loss"):
        pc.calibrate(puma, data, loss="l1")
    with pytest.raises(pc.DataError, match="robust"):
        pc.calibrate(puma, data, drop_beyond=3.0)
    with pytest.raises(pc.DataError, match="k is the tuning constant"):
        pc.calibrate(puma, data, k=1.0)
    with pytest.raises(pc.DataError, match="positive"):
        pc.calibrate(puma, data, loss="huber", k=-1.0)
    with pytest.raises(pc.DataError, match="joints per reading"):
        pc.calibrate(pc.Model.scara_rrp(), data)
    empty = pc.DataSet(6, setup_i())
    with pytest.raises(pc.DataError, match="no touches"):
        pc.calibrate(puma, empty)
    r = pc.calibrate(puma, data, max_iterations=1)
    assert r.termination in {"iteration_cap", "converged"}


def test_place_touches_fails_clearly_when_unreachable(puma):
    far = pc.Plane.from_height_and_tilts(5.0, 0.0, 0.0)
    with pytest.raises(pc.DataError, match="could be placed"):
        pc.place_touches(puma, far, 3, attempts_per_touch=2)
