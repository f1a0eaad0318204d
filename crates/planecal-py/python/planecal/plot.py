"""Optional matplotlib helpers (``pip install planecal[plot]``).

Each function draws on ``ax`` (a new figure's axes when omitted) and returns the axes. They
only plot numbers planecal already computed; nothing is recomputed here.

* :func:`residuals` — RMS (and max) residual per plane before and after a calibration.
* :func:`singular_values` — the singular-value spectrum of an observability report.
* :func:`verification_errors` — a histogram of verification errors (e.g. ``|fk − measured|``).
* :func:`study_figure` — mean verification error against touches from a study report.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence, Union

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from ._planecal import Calibration, ObservabilityReport, StudyReport

__all__ = ["residuals", "singular_values", "verification_errors", "study_figure"]


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "planecal.plot needs matplotlib, which is not installed: "
            "`pip install matplotlib` (or `pip install planecal[plot]`)"
        ) from e
    return plt


def _axes(ax: Optional["Axes"]) -> "Axes":
    if ax is not None:
        return ax
    _, ax = _pyplot().subplots()
    return ax


def residuals(calibration: "Calibration", ax: Optional["Axes"] = None, *, unit: str = "mm", show_max: bool = True) -> "Axes":
    """Bars of the RMS residual per plane (and ``points``) before and after the fit; with
    ``show_max`` the largest absolute residual as a marker. ``unit``: ``"mm"``, ``"um"`` or ``"m"``."""
    ax = _axes(ax)
    scale, label = _unit(unit)
    before = calibration.residuals_before
    after = calibration.residuals_after
    names = [r["name"] for r in before]
    x = np.arange(len(names))
    w = 0.38
    ax.bar(x - w / 2, [r["rms"] * scale for r in before], w, label="RMS before")
    ax.bar(x + w / 2, [r["rms"] * scale for r in after], w, label="RMS after")
    if show_max:
        ax.plot(x - w / 2, [r["max"] * scale for r in before], "v", color="C0", label="max before")
        ax.plot(x + w / 2, [r["max"] * scale for r in after], "v", color="C1", label="max after")
    ax.set_xticks(x)
    ax.set_xticklabels(names)
    ax.set_yscale("log")
    ax.set_ylabel(f"residual ({label})")
    ax.set_title(f"residuals per plane ({calibration.termination})")
    ax.legend()
    return ax


def singular_values(report: Union["ObservabilityReport", "Calibration"], ax: Optional["Axes"] = None) -> "Axes":
    """The singular values (log scale) with the rank threshold ``rank_tolerance · σ₁``.
    Accepts an :class:`ObservabilityReport` or a :class:`Calibration` (its observability)."""
    ax = _axes(ax)
    if hasattr(report, "observability"):
        report = report.observability
    s = np.asarray(report.singular_values)
    k = np.arange(1, len(s) + 1)
    rank = report.rank
    floor = np.finfo(float).tiny
    ax.semilogy(k[:rank], np.maximum(s[:rank], floor), "o", label="counted in the rank")
    if rank < len(s):
        ax.semilogy(k[rank:], np.maximum(s[rank:], floor), "x", color="C3", label="below the tolerance")
    if len(s):
        ax.axhline(report.rank_tolerance * s[0], color="0.5", ls="--", label=f"{report.rank_tolerance:.0e} · σ₁")
    ax.set_xlabel("index")
    ax.set_ylabel(f"singular value (columns: {report.scaling})")
    ax.set_title(f"rank {rank} of {len(s)}, condition number {report.condition_number:.3g}")
    ax.legend()
    return ax


def verification_errors(errors: Any, ax: Optional["Axes"] = None, *, bins: int = 30, unit: str = "mm", label: Optional[str] = None) -> "Axes":
    """Histogram of verification errors (m; an array, or an ``(N, 3)`` array of error vectors
    whose norms are taken), with the mean and max marked."""
    ax = _axes(ax)
    e = np.asarray(errors, dtype=float)
    if e.ndim == 2 and e.shape[1] == 3:
        e = np.linalg.norm(e, axis=1)
    e = e.ravel()
    scale, ulabel = _unit(unit)
    ax.hist(e * scale, bins=bins, alpha=0.7, label=label)
    if e.size:
        ax.axvline(e.mean() * scale, color="k", ls="--", label=f"mean {e.mean() * scale:.3g} {ulabel}")
        ax.axvline(e.max() * scale, color="C3", ls=":", label=f"max {e.max() * scale:.3g} {ulabel}")
    ax.set_xlabel(f"verification error ({ulabel})")
    ax.set_ylabel("count")
    ax.legend()
    return ax


def study_figure(report: "StudyReport", ax: Optional["Axes"] = None, *, unit: str = "mm", noises: Optional[Sequence[str]] = None) -> "Axes":
    """Mean verification error against touches (the study's figures) from a study report of
    :func:`planecal.run_study` / :func:`planecal.run_scenario`, one line per noise type; the
    paper's values, when the report has them, as dashed horizontal lines."""
    ax = _axes(ax)
    scale, ulabel = _unit(unit)
    cells = report.figure or report.table
    names = list(dict.fromkeys(c["noise"] for c in cells)) if noises is None else list(noises)
    paper = (report.paper or {}).get("noise_mm", {})
    for i, n in enumerate(names):
        cs = sorted((c for c in cells if c["noise"] == n), key=lambda c: c["touches"])
        ax.plot([c["touches"] for c in cs], [c["mean_error"] * scale for c in cs], "o-", color=f"C{i}", label=f"noise {n}")
        if n in paper:
            ax.axhline(paper[n] * 1e-3 * scale, color=f"C{i}", ls="--", lw=0.8, label=f"paper {n}")
    ax.set_xlabel("touches")
    ax.set_ylabel(f"mean verification error ({ulabel})")
    ax.set_title(f"study {report.scenario}: {report.repetitions} repetitions")
    ax.legend()
    return ax


def _unit(unit: str):
    try:
        return {"m": (1.0, "m"), "mm": (1e3, "mm"), "um": (1e6, "µm"), "µm": (1e6, "µm")}[unit]
    except KeyError:
        raise ValueError(f"unit must be 'm', 'mm' or 'um', not {unit!r}") from None
