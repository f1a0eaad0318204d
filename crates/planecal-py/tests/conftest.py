"""Shared helpers of the planecal Python tests.

Expected values are computed here independently of planecal (explicit homogeneous matrices in
numpy, finite differences of planecal's own FK), never by calling the function under test twice.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import planecal as pc

DEG = np.pi / 180.0



def three_planes(actual, n=30, seed=0, noise=50e-6):
    """Touches of `actual` on three tilted known planes (I, II, III), `n` per plane, with
    Gaussian joint noise of `noise` rad."""
    planes = [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, 10 * DEG, 0.0),
        pc.Plane.from_height_and_tilts(0.5, -10 * DEG, 5 * DEG),
    ]
    rng = np.random.default_rng(seed)
    data = pc.DataSet(actual.n_joints, planes, names=["I", "II", "III"])
    for i, p in enumerate(planes):
        q, _ = pc.place_touches(actual, p, n, seed=seed + i)
        data.add_touches(i, q + rng.normal(0.0, noise, q.shape))
    return data

def paper_study_with_repetitions(n: int) -> str:
    """The shipped paper scenario with its `repetitions` line set to `n`."""
    text, count = re.subn(r"(?m)^repetitions = \d+$", f"repetitions = {n}", pc.PAPER_STUDY)
    assert count == 1, "the paper scenario must have exactly one `repetitions` line"
    return text


def rot(axis: str, t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.eye(4)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH: Rz(θ)·Tz(d)·Tx(a)·Rx(α)."""
    return rot("z", theta) @ trans(z=d) @ trans(x=a) @ rot("x", alpha)


def hayati(theta: float, a: float, alpha: float, beta: float) -> np.ndarray:
    """Hayati: Rz(θ)·Tx(a)·Rx(α)·Ry(β)."""
    return rot("z", theta) @ trans(x=a) @ rot("x", alpha) @ rot("y", beta)


def puma_pose_numpy(q, d0=0.740, a0=0.0, tool_d=0.1, tool_a=0.05) -> np.ndarray:
    """The reference study's PUMA 560 written out with 4 × 4 matrices (docs/theory.md#the-reference-study)."""
    q = np.asarray(q, dtype=float)
    ms = [
        dh(90 * DEG, d0, a0, 0.0),
        dh(q[0], 0.0, 0.0, -90 * DEG),
        hayati(q[1], 0.4318, 0.0, 0.0),
        dh(q[2], 0.14909, -0.02032, 90 * DEG),
        dh(q[3], 0.43307, 0.0, -90 * DEG),
        dh(q[4], 0.0, 0.0, 90 * DEG),
        dh(q[5], tool_d, tool_a, 0.0),
    ]
    out = np.eye(4)
    for m in ms:
        out = out @ m
    return out


def random_configs(model: pc.Model, n: int, rng: np.random.Generator) -> np.ndarray:
    lim = np.clip(model.joint_limits, -np.pi, np.pi)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, model.n_joints))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)


@pytest.fixture
def puma() -> pc.Model:
    return pc.Model.puma560()


@pytest.fixture
def scara() -> pc.Model:
    return pc.Model.scara_rrp()
