"""FK of real robots (UR5, Panda from example-robot-data) against Pinocchio.

Skipped unless `pip install pin example-robot-data` (run-tests.sh installs them by default).
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import planecal as pc

pin = pytest.importorskip("pinocchio")

TOL = 1e-9  # m


def robots_dir() -> pathlib.Path:
    """example-robot-data ships only data, under site-packages/cmeel.prefix/share/... ."""
    import os
    import site
    import sys

    candidates = []
    if os.environ.get("EXAMPLE_ROBOT_DATA_DIR"):
        candidates.append(pathlib.Path(os.environ["EXAMPLE_ROBOT_DATA_DIR"]))
    # pinocchio lives in cmeel.prefix/lib/pythonX.Y/site-packages/pinocchio.
    candidates.append(pathlib.Path(pin.__file__).resolve().parents[4] / "share" / "example-robot-data" / "robots")
    for sp in [*site.getsitepackages(), *sys.path]:
        candidates.append(pathlib.Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots")
    for d in candidates:
        if (d / "ur_description").is_dir():
            return d
    pytest.skip("example-robot-data is not installed (pip install example-robot-data)")


CASES = [
    ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8"),
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand"),
]


def pin_q(pmodel, names, q):
    """Pinocchio configuration with our joints set by name (other joints at neutral)."""
    qp = pin.neutral(pmodel)
    for name, v in zip(names, q):
        j = pmodel.getJointId(name)
        assert j < pmodel.njoints, f"pinocchio has no joint {name}"
        i, nq = pmodel.idx_qs[j], pmodel.nqs[j]
        if nq == 1:
            qp[i] = v
        else:  # continuous joint: (cos, sin)
            qp[i], qp[i + 1] = np.cos(v), np.sin(v)
    return qp


@pytest.mark.parametrize("rel,base,tip", CASES)
def test_fk_matches_pinocchio(rel, base, tip):
    path = robots_dir() / rel
    tool = np.array([0.01, -0.02, 0.03])
    ours = pc.Model.from_urdf(path, base, tip, tool_point=tool)
    pmodel = pin.buildModelFromUrdf(str(path))
    pdata = pmodel.createData()
    fb, ft = pmodel.getFrameId(base), pmodel.getFrameId(tip)
    assert fb < len(pmodel.frames) and ft < len(pmodel.frames)

    rng = np.random.default_rng(5)
    lim = np.clip(ours.joint_limits, -np.pi, np.pi)
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(200, ours.n_joints))
    poses = ours.fk_pose(qs)
    pts = ours.fk(qs)
    for q, T, p in zip(qs, poses, pts):
        pin.framesForwardKinematics(pmodel, pdata, pin_q(pmodel, ours.joint_names, q))
        rel_pose = pdata.oMf[fb].inverse() * pdata.oMf[ft]
        R, t = rel_pose.rotation, rel_pose.translation
        np.testing.assert_allclose(T[:3, :3], R, atol=TOL)
        np.testing.assert_allclose(T[:3, 3], t + R @ tool, atol=TOL)
        np.testing.assert_allclose(p, t + R @ tool, atol=TOL)


def test_joint_jacobian_matches_pinocchio():
    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    ours = pc.Model.from_urdf(path, "base_link", "tool0")
    pmodel = pin.buildModelFromUrdf(str(path))
    pdata = pmodel.createData()
    ft = pmodel.getFrameId("tool0")
    rng = np.random.default_rng(6)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 6)):
        qp = pin_q(pmodel, ours.joint_names, q)
        J = pin.computeFrameJacobian(pmodel, pdata, qp, ft, pin.LOCAL_WORLD_ALIGNED)
        # Pinocchio's Jacobian is in its world frame; ours in base_link's.
        Rb = pdata.oMf[pmodel.getFrameId("base_link")].rotation
        ours_J = ours.joint_jacobian(q)
        cols = [pmodel.idx_vs[pmodel.getJointId(n)] for n in ours.joint_names]
        np.testing.assert_allclose(ours_J[:3], Rb.T @ J[:3, cols], atol=TOL)
        np.testing.assert_allclose(ours_J[3:], Rb.T @ J[3:, cols], atol=TOL)
