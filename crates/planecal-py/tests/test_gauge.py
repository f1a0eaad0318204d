"""The gauge block and the length reference through the bindings (issue 18)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import planecal as pc

DEG = np.pi / 180


def planes_and_block():
    planes = [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, 10 * DEG, 0.0),
        pc.Plane.from_height_and_tilts(0.5, -10 * DEG, 5 * DEG),
    ]
    # A 300 mm block between z = 0.1 and z = 0.4: the first face is the bottom, facing down.
    bottom = pc.Plane([0.0, 0.0, -1.0], 0.1)
    top = pc.Plane([0.0, 0.0, 1.0], -0.4)
    return planes, [bottom, top]


def data_set(model, with_block: bool, n: int = 30):
    planes, faces = planes_and_block()
    every = planes + (faces if with_block else [])
    names = ["I", "II", "III", "block.a", "block.b"][: len(every)]
    data = pc.DataSet(model.n_joints, every, names=names, estimated=True)
    for i, p in enumerate(every):
        q, _ = pc.place_touches(model, p, n, seed=10 + i)
        data.add_touches(i, q)
    if with_block:
        data.add_gauge("block", ("block.a", "block.b"), 0.3, tolerance=2e-6)
    return data


def test_lost_scale_offers_priced_fixes(puma):
    report = pc.observe(puma, data_set(puma, False))
    lr = report.length_reference
    assert lr["scale_lost"], report.summary()
    kinds = [f["kind"] for f in lr["fixes"]]
    assert kinds == ["known_plane", "known_length", "gauge_block"]
    for f in lr["fixes"]:
        assert f["predicted"] is not None and 0 < f["predicted"]["mean"] < 1e-3, f
    assert "lose the robot's scale" in report.summary()


def test_gauge_fixes_the_scale_and_survives_pickling(puma):
    data = data_set(puma, True)
    assert data.gauges == [{"name": "block", "faces": [3, 4], "separation": 0.3, "tolerance": 2e-6}]
    report = pc.observe(puma, data)
    lr = report.length_reference
    assert not lr["scale_lost"] and lr["gauges"][0]["name"] == "block", report.summary()
    assert lr["gauges"][0]["relative_scale_uncertainty"] == pytest.approx(2e-6 / 0.3)
    back = pickle.loads(pickle.dumps(data))
    assert back.gauges == data.gauges and back.n_touches == data.n_touches
    cal = pc.calibrate(puma, data)
    assert cal.is_calibration, cal.termination


def test_bad_gauges_are_refused(puma):
    data = data_set(puma, False)
    with pytest.raises(ValueError, match="finite and positive"):
        data.add_gauge("g", (0, 1), 0.0)
    with pytest.raises(ValueError, match="both faces"):
        data.add_gauge("g", ("I", "I"), 0.1)
    with pytest.raises(ValueError, match="no plane is named"):
        data.add_gauge("g", ("I", "nope"), 0.1)
