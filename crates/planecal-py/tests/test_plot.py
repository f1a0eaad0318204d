"""planecal.plot: a clear ImportError without matplotlib, working plots with it."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import planecal as pc
import planecal.plot as pcplot


def test_clear_import_error_without_matplotlib(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match="pip install matplotlib"):
        pcplot.verification_errors([1e-4, 2e-4])


@pytest.fixture
def calibration():
    nominal = pc.Model.puma560()
    actual = pc.perturb(nominal, 1e-3, np.radians(0.1), seed=2)
    planes = [
        pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
        pc.Plane.from_height_and_tilts(0.3, np.radians(10), 0.0),
        pc.Plane.from_height_and_tilts(0.5, np.radians(-10), np.radians(5)),
    ]
    data = pc.DataSet(6, planes, names=["I", "II", "III"])
    for i, p in enumerate(planes):
        data.add_touches(i, pc.place_touches(actual, p, 30, seed=i)[0])
    return pc.calibrate(nominal, data), actual


def test_plots(calibration):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cal, actual = calibration
    ax = pcplot.residuals(cal)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["I", "II", "III"]
    pcplot.singular_values(cal)
    pcplot.singular_values(cal.observability)
    q, x = pc.place_touches(actual, pc.Plane.from_height_and_tilts(0.2, 0.0, 0.0), 20, seed=9)
    pcplot.verification_errors(cal.model.fk(q) - x, unit="um")
    pcplot.study_figure(pc.run_study(seeds=1))
    with pytest.raises(ValueError, match="unit"):
        pcplot.residuals(cal, unit="furlong")
    plt.close("all")
