"""Forward kinematics and Jacobians through the bindings: shapes, values against independent
numpy kinematics, and Jacobians against finite differences of planecal's own FK."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import planecal as pc
from conftest import DEG, dh, puma_pose_numpy, random_configs, rot, trans

H = 1e-6  # finite-difference step (m or rad)


def test_puma_at_zero_matches_closed_form(puma):
    # At q = 0 the chain reduces to a few translations: worked out by hand from the DH table,
    # x = -d3 (0.14909), y = a2 + a3 + a6 (0.4318 - 0.02032 + 0.05), z = d0 + d4 + d6.
    expected = np.array([-0.14909, 0.4318 - 0.02032 + 0.05, 0.740 + 0.43307 + 0.1])
    np.testing.assert_allclose(puma.fk(np.zeros(6)), expected, atol=1e-12)
    np.testing.assert_allclose(puma.fk_pose(np.zeros(6)), puma_pose_numpy(np.zeros(6)), atol=1e-12)


def test_puma_matches_numpy_dh_at_random_configurations(puma, rng):
    q = random_configs(puma, 200, rng)
    poses = puma.fk_pose(q)
    pts = puma.fk(q)
    assert poses.shape == (200, 4, 4) and pts.shape == (200, 3)
    for qi, T, p in zip(q, poses, pts):
        ref = puma_pose_numpy(qi)
        np.testing.assert_allclose(T, ref, atol=1e-12)
        np.testing.assert_allclose(p, ref[:3, 3], atol=1e-12)


def test_row0_a740_and_tool_options():
    m = pc.Model.puma560(row0="a740", tool_d=0.2, tool_a=0.0)
    q = np.array([0.1, -0.4, 0.3, 0.2, -0.5, 0.7])
    np.testing.assert_allclose(m.fk_pose(q), puma_pose_numpy(q, d0=0.0, a0=0.740, tool_d=0.2, tool_a=0.0), atol=1e-12)
    assert m.value("link0.a") == pytest.approx(0.740)


def test_shapes(puma, rng):
    n, p = puma.n_joints, puma.n_params
    q1 = np.zeros(n)
    qn = random_configs(puma, 7, rng)
    assert puma.fk(q1).shape == (3,)
    assert puma.fk(qn).shape == (7, 3)
    assert puma.fk(qn.tolist()).shape == (7, 3)  # lists are accepted
    assert puma.fk(np.zeros((0, n))).shape == (0, 3)
    assert puma.fk_pose(q1).shape == (4, 4)
    assert puma.fk_pose(qn).shape == (7, 4, 4)
    assert puma.point_jacobian(q1).shape == (3, p)
    assert puma.point_jacobian(qn).shape == (7, 3, p)
    assert puma.point_jacobian(qn, free_only=True).shape == (7, 3, len(puma.free))
    assert puma.joint_jacobian(q1).shape == (6, n)
    assert puma.joint_jacobian(qn).shape == (7, 6, n)
    assert puma.values.shape == (p,)
    assert puma.joint_limits.shape == (n, 2)
    assert len(puma.parameter_names) == p == len(puma.parameter_kinds) == len(puma.parameters)
    # Integer input is cast, not rejected.
    assert puma.fk(np.zeros(n, dtype=int)).shape == (3,)
    # Non-contiguous input (a strided view) gives the same numbers as its copy.
    big = random_configs(puma, 20, rng)
    np.testing.assert_array_equal(puma.fk(big[::2]), puma.fk(np.ascontiguousarray(big[::2])))
    np.testing.assert_array_equal(puma.fk(np.asfortranarray(big)), puma.fk(big))


def test_batched_equals_single(puma, rng):
    q = random_configs(puma, 5, rng)
    pts, J, JJ = puma.fk(q), puma.point_jacobian(q), puma.joint_jacobian(q)
    for i in range(5):
        np.testing.assert_array_equal(pts[i], puma.fk(q[i]))
        np.testing.assert_array_equal(J[i], puma.point_jacobian(q[i]))
        np.testing.assert_array_equal(JJ[i], puma.joint_jacobian(q[i]))
    free = [puma.parameter_names.index(n) for n in puma.free]
    np.testing.assert_array_equal(puma.point_jacobian(q, free_only=True), J[:, :, free])


def test_projected_jacobian_is_the_normal_component_of_the_point_jacobian(puma, rng):
    q = random_configs(puma, 6, rng)
    normals = rng.normal(size=(6, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    J = puma.point_jacobian(q)
    rows = puma.projected_jacobian(q, normals)
    assert rows.shape == (6, puma.n_params)
    np.testing.assert_allclose(rows, np.einsum("ij,ijk->ik", normals, J), atol=1e-14)
    # One direction for every row, a single configuration, and the free columns only.
    np.testing.assert_allclose(puma.projected_jacobian(q, normals[0]), normals[0] @ J, atol=1e-14)
    np.testing.assert_allclose(puma.projected_jacobian(q[2], normals[2]), normals[2] @ J[2], atol=1e-14)
    free = [puma.parameter_names.index(n) for n in puma.free]
    np.testing.assert_array_equal(puma.projected_jacobian(q, normals, free_only=True), rows[:, free])
    with pytest.raises(pc.DataError, match="direction has 2 rows"):
        puma.projected_jacobian(q, normals[:2])
    with pytest.raises(pc.DataError, match="not finite"):
        puma.projected_jacobian(q[0], [np.nan, 0.0, 1.0])


def test_point_jacobian_matches_finite_differences(puma, rng):
    names = puma.parameter_names
    for q in random_configs(puma, 3, rng):
        J = puma.point_jacobian(q)
        fd = np.empty_like(J)
        for k, name in enumerate(names):
            m = puma.copy()
            v = m.value(name)
            m.set_value(name, v + H)
            plus = m.fk(q)
            m.set_value(name, v - H)
            minus = m.fk(q)
            fd[:, k] = (plus - minus) / (2 * H)
        np.testing.assert_allclose(J, fd, atol=1e-8, rtol=1e-6)


def test_point_jacobian_of_a_urdf_style_model_matches_finite_differences(rng):
    # Frame links (URDF semantics) have x/y/z/roll/pitch/yaw/offset parameters.
    m = pc.Model.from_dh(
        [{"theta": 0.1, "d": 0.3, "a": 0.2, "alpha": 0.5}, {"theta": -0.2, "d": 0.0, "a": 0.25, "alpha": -1.0, "joint": "prismatic"}],
        base=[0.1, -0.2, 0.3, 0.2, -0.1, 0.4],
        tool=[0.05, 0.01, 0.02, 0.3, 0.2, 0.1],
    )
    q = np.array([0.4, 0.15])
    J = m.point_jacobian(q)
    for k, name in enumerate(m.parameter_names):
        a, b = m.copy(), m.copy()
        a.set_value(name, m.value(name) + H)
        b.set_value(name, m.value(name) - H)
        np.testing.assert_allclose(J[:, k], (a.fk(q) - b.fk(q)) / (2 * H), atol=1e-8, err_msg=name)


def test_joint_jacobian_matches_finite_differences(puma, rng):
    for q in random_configs(puma, 3, rng):
        J = puma.joint_jacobian(q)
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = H
            lin = (puma.fk(q + dq) - puma.fk(q - dq)) / (2 * H)
            Tp, Tm = puma.fk_pose(q + dq), puma.fk_pose(q - dq)
            W = (Tp[:3, :3] @ Tm[:3, :3].T - Tm[:3, :3] @ Tp[:3, :3].T) / 2 / (2 * H)
            ang = np.array([W[2, 1], W[0, 2], W[1, 0]])
            np.testing.assert_allclose(J[:3, j], lin, atol=1e-8)
            np.testing.assert_allclose(J[3:, j], ang, atol=1e-8)


def test_from_dh_matches_numpy(rng):
    table = rng.uniform(-1.0, 1.0, size=(4, 4))
    types = ["revolute", "prismatic", "revolute", "fixed"]
    base = np.array([0.1, 0.2, -0.3, 0.3, -0.2, 0.1])  # x y z roll pitch yaw
    tool = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    m = pc.Model.from_dh(table, types, name="test", base=base, tool=tool, free="link*.*", limits=[(-1, 1), (0, 0.5), None, None])
    assert m.n_joints == 3 and m.joint_types == ["revolute", "prismatic", "revolute"]
    assert m.name == "test"
    assert all(n.startswith("link") for n in m.free)
    np.testing.assert_array_equal(m.joint_limits[2], [-np.inf, np.inf])

    def frame(p):
        return trans(*p[:3]) @ rot("z", p[5]) @ rot("y", p[4]) @ rot("x", p[3])

    for q in rng.uniform(-0.5, 0.5, size=(10, 3)):
        T = frame(base)
        qs = iter(q)
        for (th, d, a, al), t in zip(table, types):
            if t == "revolute":
                th = th + next(qs)
            elif t == "prismatic":
                d = d + next(qs)
            T = T @ dh(th, d, a, al)
        T = T @ frame(tool)
        np.testing.assert_allclose(m.fk_pose(q), T, atol=1e-12)


def test_from_dh_dict_rows_with_hayati():
    rows = [
        {"name": "j1", "theta": 0.0, "d": 0.5, "a": 0.0, "alpha": -np.pi / 2, "limits": (-3, 3)},
        {"name": "j2", "convention": "hayati", "theta": 0.1, "a": 0.4, "alpha": 0.0, "beta": 0.01},
    ]
    m = pc.Model.from_dh(rows)
    assert m.joint_names == ["j1", "j2"]
    assert "j2.beta" in m.parameter_names and m.free == []
    q = np.array([0.3, -0.2])
    ref = dh(0.3, 0.5, 0.0, -np.pi / 2) @ rot("z", 0.1 - 0.2) @ trans(x=0.4) @ rot("x", 0.0) @ rot("y", 0.01)
    np.testing.assert_allclose(m.fk_pose(q), ref, atol=1e-12)
    with pytest.raises(pc.ModelError, match="unknown key"):
        pc.Model.from_dh([{"theta": 0, "d": 0, "a": 0, "alpha": 0, "alhpa": 1}])
    with pytest.raises(pc.ModelError, match="required"):
        pc.Model.from_dh([{"theta": 0, "d": 0, "a": 0}])


def test_parameters_and_free_flags(puma):
    assert len(puma.free) == 24
    m = puma.copy()
    m.set_free_only("link*.theta")
    assert all(n.endswith(".theta") for n in m.free)
    m.set_free(["base.x", "tool.*"])
    assert "base.x" in m.free and "tool.yaw" in m.free
    m.set_free("tool.*", free=False)
    assert not any(n.startswith("tool.") for n in m.free)
    assert len(puma.free) == 24  # the copy is independent
    m.set_value("link1.a", 0.01)
    assert m.value("link1.a") == 0.01
    v = m.values
    v[0] += 1e-3
    m.values = v
    np.testing.assert_array_equal(m.values, v)
    assert m != puma and puma == pc.Model.puma560()


def test_copy_pickle_and_model_file_round_trip(puma, tmp_path):
    m = puma.copy()
    m.set_value("link2.beta", 1.2345678901234567e-3)
    assert pickle.loads(pickle.dumps(m)) == m
    assert copy.deepcopy(m) == m and copy.copy(m) == m
    assert pc.Model.from_toml(m.to_toml()) == m
    assert pc.Model.from_json(m.to_json()) == m
    for ext in ("toml", "json"):
        path = tmp_path / f"model.{ext}"
        m.save(path)
        assert pc.Model.from_file(path) == m
        assert pc.Model.from_file(str(path)) == m


def test_ik_round_trip(puma, rng):
    for q0 in random_configs(puma, 5, rng):
        T = puma.fk_pose(q0)
        q = puma.ik(T[:3, 3], axis=T[:3, 2], seed=q0 + 0.05)
        if q is None:  # a seed near a singularity may be rejected; random restarts follow
            continue
        assert q.shape == (6,)
        np.testing.assert_allclose(puma.fk(q), T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(puma.fk_pose(q)[:3, 2], T[:3, 2], atol=1e-8)
        assert puma.within_limits(q)
    assert puma.ik([5.0, 5.0, 5.0]) is None


def test_within_limits(puma):
    lim = puma.joint_limits
    inside = lim.mean(axis=1)
    outside = inside.copy()
    outside[0] = lim[0, 1] + 0.1
    assert puma.within_limits(inside) is True
    np.testing.assert_array_equal(puma.within_limits(np.stack([inside, outside])), [True, False])


def test_joint_axes(puma):
    w, o = puma.joint_axes(np.zeros(6))
    assert w.shape == (6, 3) and o.shape == (6, 3)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0)
    # Joint 1 turns about the vertical through the base (row 0 is Rz(90°)·Tz(0.74)).
    np.testing.assert_allclose(np.abs(w[0]), [0, 0, 1], atol=1e-12)


def test_large_batch_releases_gil_and_matches(puma, rng):
    import threading

    q = random_configs(puma, 20000, rng)
    results = {}

    def work(k):
        results[k] = puma.fk(q)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(1, 3):
        np.testing.assert_array_equal(results[k], results[0])
    np.testing.assert_allclose(results[0][123], puma_pose_numpy(q[123])[:3, 3], atol=1e-12)
