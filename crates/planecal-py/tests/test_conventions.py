"""Joint conventions, the diagnosis and the sanity checks through the bindings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planecal as pc

MATE = Path(__file__).resolve().parents[3] / "tests" / "data" / "mate"


def mate_data(model, joints=None):
    planes = [pc.Plane([1, 0, 0], -0.3044), pc.Plane([0, 1, 0], 0.43791), pc.Plane([0, 0, 1], 0.004)]
    data = pc.DataSet(3, planes, names=["x_plane", "y_plane", "z_plane"])
    rows = [l.split(",") for l in (MATE / "touches.csv").read_text().splitlines() if l and not l.startswith(("#", "plane"))]
    for name in ("x_plane", "y_plane", "z_plane"):
        q = np.radians([[float(v) for v in r[1:]] for r in rows if r[0] == name])
        data.add_touches(name, q, joints=joints)
    return data


def test_conventions_formula_and_declarations():
    m = pc.Model.from_urdf(MATE / "mate.urdf", "Base", "end_effector")
    c = pc.JointConventions(m, {"q_1": {"sign": -1}, "q_3": {"offset": 90.0, "scale": 2.0}})
    q = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 0.5]])
    got = c.apply(q)
    np.testing.assert_allclose(got[:, 0], -q[:, 0])
    np.testing.assert_allclose(got[:, 1], q[:, 1])
    np.testing.assert_allclose(got[:, 2], 2.0 * q[:, 2] + np.pi / 2)
    assert c.apply(q[0]).shape == (3,)
    assert c.declarations() == ["joint.q_1 = { sign = -1 }", "joint.q_3 = { scale = 2, offset = 90 }"]
    assert pc.JointConventions.load(MATE / "joints.toml", m).declarations() == ["joint.q_1 = { sign = -1 }"]


@pytest.mark.parametrize(
    "joints, words",
    [({"q_9": {"sign": -1}}, "no joint"), ({"q_1": {"scale": 0}}, "non-zero"), ({"q_1": {"sign": 2}}, "sign must be"),
     ({"q_1": {"unit": "gon"}}, "unknown unit"), ({"q_1": {"sgn": -1}}, "unknown key")],
)
def test_bad_conventions_raise_naming_the_key(joints, words):
    m = pc.Model.from_urdf(MATE / "mate.urdf", "Base", "end_effector")
    with pytest.raises(pc.PlanecalError, match=words):
        pc.JointConventions(m, joints)


def test_mate_diagnosis_names_q1_and_the_declared_convention_clears_it():
    m = pc.Model.from_urdf(MATE / "mate.urdf", "Base", "end_effector")
    d = pc.diagnose(m, mate_data(m))
    assert isinstance(d, pc.Diagnosis) and d.to_dict()["trials"] == d.trials
    f = d.trials[d.finding]
    assert f["hypothesis"] == {"kind": "reversed", "joint": "q_1"}
    assert f["declaration"] == ["joint.q_1 = { sign = -1 }"]
    fixed = mate_data(m, joints=pc.JointConventions.load(MATE / "joints.toml", m))
    assert pc.diagnose(m, fixed)["finding"] is None  # the pre-class dict access still works
    checks = pc.sanity_checks(m, fixed, pc.calibrate(m, fixed))
    assert isinstance(checks, pc.SanityReport) and checks.to_dict() == {"data": checks.data, "fit": checks.fit}
    assert len(checks.data["outside_limits"]) == 9
    assert checks.data["duplicates"] == []
    assert checks.fit["k"] == 3.0
