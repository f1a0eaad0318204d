"""Every URDF that example-robot-data ships, against Pinocchio.

For each file Pinocchio loads, take the longest movable chain from the root link (the path of
revolute, continuous, prismatic and fixed joints with the most moving joints; floating and
planar joints end a path). planecal must either load that chain with forward kinematics
(position and rotation) equal to Pinocchio's within 1e-12 at random configurations, or refuse it
only for a mimic joint inside it (and then load the chain that ends before the mimic joint).
The calibrated URDF planecal writes for the chain (nominal values) must load back in Pinocchio
with the same kinematics, at the tip link and at the added tool link.

Skipped unless `pip install pin example-robot-data` (run-tests.sh installs them by default).
"""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import planecal as pc

pin = pytest.importorskip("pinocchio")

TOL = 1e-12  # m and rotation-matrix entries
MOVING = {"revolute", "continuous", "prismatic"}
CHAIN = MOVING | {"fixed"}
TOOL = np.array([0.01, -0.02, 0.03])  # m, in the tip link
CONFIGURATIONS = 20


from test_pinocchio import pin_q, robots_dir  # noqa: E402  (one place for each)


def urdf_files() -> list[pathlib.Path]:
    try:
        root = robots_dir()
    except pytest.skip.Exception:
        return []
    return sorted(root.rglob("*.urdf"))


class Joint:
    def __init__(self, el: ET.Element):
        self.name = el.get("name")
        self.type = el.get("type")
        self.parent = el.find("parent").get("link")
        self.child = el.find("child").get("link")
        self.mimic = el.find("mimic") is not None


def longest_chain(path: pathlib.Path) -> tuple[str, str, list[Joint]]:
    """(root link, tip link, joints from root to tip) of the longest movable chain."""
    robot = ET.parse(path).getroot()
    links = [link.get("name") for link in robot.findall("link")]
    joints = [Joint(j) for j in robot.findall("joint")]
    children = {}
    child_links = set()
    for j in joints:
        children.setdefault(j.parent, []).append(j)
        child_links.add(j.child)
    root = next(link for link in links if link not in child_links)
    best = (root, [])
    stack = [(root, [])]
    while stack:
        link, path_ = stack.pop()
        moving = sum(j.type in MOVING for j in path_)
        best_moving = sum(j.type in MOVING for j in best[1])
        if (moving, -len(path_)) > (best_moving, -len(best[1])):
            best = (link, path_)
        for j in reversed(children.get(link, [])):
            if j.type in CHAIN:
                stack.append((j.child, [*path_, j]))
    return root, best[0], best[1]


def assert_same_fk(ours, pmodel, base, tip, joint_names, tool, seed):
    """planecal's pose of `tip` (with `tool`) in `base` equals Pinocchio's at random configurations."""
    pdata = pmodel.createData()
    fb, ft = pmodel.getFrameId(base), pmodel.getFrameId(tip)
    assert fb < len(pmodel.frames) and ft < len(pmodel.frames), (base, tip)
    rng = np.random.default_rng(seed)
    lim = np.clip(ours.joint_limits, -np.pi, np.pi)
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(CONFIGURATIONS, ours.n_joints))
    for q, T in zip(qs, ours.fk_pose(qs)):
        pin.framesForwardKinematics(pmodel, pdata, pin_q(pmodel, joint_names, q))
        rel = pdata.oMf[fb].inverse() * pdata.oMf[ft]
        R, t = rel.rotation, rel.translation
        np.testing.assert_allclose(T[:3, :3], R, rtol=0, atol=TOL)
        np.testing.assert_allclose(T[:3, 3], t + R @ tool, rtol=0, atol=TOL)


def pinocchio_model(path):
    try:
        return pin.buildModelFromUrdf(str(path))
    except Exception as e:  # noqa: BLE001 (Pinocchio raises bare RuntimeErrors)
        pytest.skip(f"Pinocchio does not load {path.name}: {e}")


@pytest.mark.parametrize("path", urdf_files(), ids=lambda p: p.name)
def test_urdf_loads_like_pinocchio(path, tmp_path):
    pmodel = pinocchio_model(path)
    base, tip, chain = longest_chain(path)
    moving = [j.name for j in chain if j.type in MOVING]
    if not moving:
        pytest.skip(f"{path.name} has no moving joint below its root link")
    mimic = next((j for j in chain if j.mimic), None)
    if mimic is not None:
        with pytest.raises(pc.InputError, match="mimic"):
            pc.Model.from_urdf(path, base, tip, tool_point=TOOL)
        # The chain that ends before the mimic joint loads.
        chain = chain[: chain.index(mimic)]
        moving = [j.name for j in chain if j.type in MOVING]
        if not moving:
            return
        tip = chain[-1].child
    ours = pc.Model.from_urdf(path, base, tip, tool_point=TOOL)
    assert ours.n_joints == len(moving)
    assert_same_fk(ours, pmodel, base, tip, moving, TOOL, seed=len(moving))

    out = tmp_path / "calibrated.urdf"
    ours.export_urdf(path, base, tip, out)
    back = pin.buildModelFromUrdf(str(out))
    assert_same_fk(ours, back, base, tip, moving, TOOL, seed=1)
    assert_same_fk(ours, back, base, "planecal_tool", moving, np.zeros(3), seed=2)


def test_every_file_is_tried():
    """The set is the one example-robot-data ships (69 URDFs when this test was written)."""
    files = urdf_files()
    if not files:
        pytest.skip("example-robot-data is not installed")
    assert len(files) >= 60, len(files)
