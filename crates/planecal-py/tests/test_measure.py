"""Planes and data sets through the bindings."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import planecal as pc


def test_plane_constructors():
    p = pc.Plane([0, 0, 2], -1.0)  # normalised: z - 0.5 = 0
    np.testing.assert_allclose(p.normal, [0, 0, 1])
    assert p.offset == pytest.approx(-0.5)
    q = pc.Plane.from_points([0, 0, 0.5], [1, 0, 0.5], [0, 1, 0.5])
    assert abs(q.signed_distance([3.0, -2.0, 0.5])) < 1e-15
    np.testing.assert_allclose(np.abs(q.normal), [0, 0, 1])
    h = pc.Plane.from_height_and_tilts(0.3, np.radians(10), 0.0)
    # The z = 0 plane of Tz(h)·Rx(ax): normal is Rx(ax)·e_z, passes through (0, 0, h).
    np.testing.assert_allclose(h.normal, [0, -np.sin(np.radians(10)), np.cos(np.radians(10))], atol=1e-15)
    assert h.signed_distance([0, 0, 0.3]) == pytest.approx(0.0, abs=1e-15)
    T = np.eye(4)
    T[:3, 3] = [0, 0, 0.3]
    assert pc.Plane.from_frame(T) == pc.Plane([0, 0, 1], -0.3)
    assert pickle.loads(pickle.dumps(h)) == h
    assert "Plane(normal=" in repr(h)


def test_plane_fit_and_batched_distance(rng):
    true = pc.Plane([0.1, -0.2, 1.0], -0.4)
    u, v = true.tangent_basis()
    assert abs(u @ true.normal) < 1e-15 and abs(v @ true.normal) < 1e-15
    uv = rng.uniform(-1, 1, size=(100, 2))
    pts = true.project(uv[:, :1] * u + uv[:, 1:] * v) + 1e-6 * rng.standard_normal((100, 1)) * true.normal
    fit, rms = pc.Plane.fit(pts)
    assert rms == pytest.approx(1e-6, rel=0.3)
    assert abs(abs(fit.normal @ true.normal) - 1) < 1e-9
    d = fit.signed_distance(pts)
    assert d.shape == (100,)
    np.testing.assert_allclose(d, pts @ fit.normal + fit.offset, atol=1e-15)
    assert isinstance(fit.signed_distance(pts[0]), float)
    assert true.project(pts).shape == (100, 3)
    with pytest.raises(pc.DataError, match="collinear"):
        pc.Plane.fit([[0, 0, 0], [1, 0, 0], [2, 0, 0]])


def test_plane_transformed():
    p = pc.Plane([0, 0, 1], 0.0)
    T = np.eye(4)
    T[:3, 3] = [0, 0, 1.0]  # x_new = x_old + e_z
    moved = p.transformed(T)
    assert moved.signed_distance([0, 0, 1.0]) == pytest.approx(0.0)
    with pytest.raises(pc.DataError, match="rotation"):
        p.transformed(np.diag([2.0, 1.0, 1.0, 1.0]))


def test_bad_planes():
    with pytest.raises(pc.DataError, match="invalid plane"):
        pc.Plane([0, 0, 0], 1.0)
    with pytest.raises(pc.DataError):
        pc.Plane([np.nan, 0, 1], 1.0)
    with pytest.raises(pc.DataError, match="collinear"):
        pc.Plane.from_points([0, 0, 0], [1, 1, 1], [2, 2, 2])
    with pytest.raises(pc.DataError, match=r"shape \(3,\)"):
        pc.Plane([0, 1], 0.0)


def test_dataset_touches_and_points():
    planes = [pc.Plane([0, 0, 1], 0.0), pc.Plane([1, 0, 0], -0.5)]
    d = pc.DataSet(3, planes, names=["floor", "wall"], estimated=[False, True])
    assert d.plane_names == ["floor", "wall"] and d.estimated == [False, True]
    d.add_touches(0, np.zeros((4, 3)))
    d.add_touches("wall", [0.1, 0.2, 0.3])
    d.add_points(np.ones((2, 3)), np.zeros((2, 3)))
    d.add_points([0.0, 0.0, 0.1], [1.0, 2.0, 3.0])
    assert (d.n_touches, d.n_points, d.n_rows) == (5, 3, 5 + 9)
    assert d.touches_per_plane == [4, 1]
    idx, q = d.touches()
    np.testing.assert_array_equal(idx, [0, 0, 0, 0, 1])
    np.testing.assert_array_equal(q[-1], [0.1, 0.2, 0.3])
    qp, t = d.points()
    assert qp.shape == (3, 3) and t.shape == (3, 3)
    np.testing.assert_array_equal(t[-1], [1, 2, 3])
    s = d.subset([0, 4], [2])
    assert (s.n_touches, s.n_points) == (2, 1)
    assert "floor" in repr(d) and "wall*" in repr(d)
    e = pc.DataSet(3, planes, estimated=True)
    assert e.estimated == [True, True] and e.plane_names == ["plane0", "plane1"]


def test_dataset_rejects_bad_input_atomically():
    d = pc.DataSet(3, [pc.Plane([0, 0, 1], 0.0)])
    bad = np.zeros((5, 3))
    bad[3, 1] = np.nan
    with pytest.raises(pc.DataError, match="not finite"):
        d.add_touches(0, bad)
    assert d.n_touches == 0  # nothing of the failed batch was added
    with pytest.raises(pc.DataError, match=r"shape \(3,\) or \(N, 3\)"):
        d.add_touches(0, np.zeros((2, 4)))
    with pytest.raises(pc.DataError, match="out of range"):
        d.add_touches(1, np.zeros(3))
    with pytest.raises(pc.DataError, match="out of range"):
        d.add_touches(-1, np.zeros(3))
    with pytest.raises(pc.DataError, match="no plane is named"):
        d.add_touches("ceiling", np.zeros(3))
    with pytest.raises(pc.DataError, match="disagree"):
        d.add_points(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(pc.DataError, match="names given"):
        pc.DataSet(3, [pc.Plane([0, 0, 1], 0.0)], names=["a", "b"])
    with pytest.raises(pc.DataError, match="two planes are named"):
        pc.DataSet(3, [pc.Plane([0, 0, 1], 0.0)] * 2, names=["a", "a"])
    with pytest.raises(pc.DataError, match="estimated flags"):
        pc.DataSet(3, [pc.Plane([0, 0, 1], 0.0)], estimated=[True, False])


def test_dataset_pickles_exactly(rng):
    planes = [pc.Plane([0.1, 0.2, 1.0], -0.3), pc.Plane.from_height_and_tilts(0.2, 0.1, -0.05)]
    d = pc.DataSet(6, planes, names=["a", "b"], estimated=[False, True])
    d.add_touches("a", rng.uniform(-1, 1, size=(7, 6)))
    d.add_touches("b", rng.uniform(-1, 1, size=(3, 6)))
    d.add_points(rng.uniform(-1, 1, size=(2, 6)), rng.uniform(-1, 1, size=(2, 3)))
    e = pickle.loads(pickle.dumps(d))
    assert (e.plane_names, e.estimated, e.n_touches, e.n_points) == (d.plane_names, d.estimated, 10, 2)
    assert e.planes == d.planes
    for x, y in zip(d.touches() + d.points(), e.touches() + e.points()):
        np.testing.assert_array_equal(x, y)
