"""The HTML report from Python: `_repr_html_` (Jupyter) and `to_html(path)` of each result
type render the core's page, the one `planecal … --report-html` writes."""

from __future__ import annotations

import re

import numpy as np
import pytest

import planecal as pc

from conftest import DEG, three_planes



def first_heading(html: str) -> str:
    m = re.search(r"<h1>(.*?)</h1>", html, re.S)
    assert m, "the page has no <h1>"
    return m.group(1)


def check_page(result, sections, tmp_path) -> str:
    """The page of `result`: an HTML element first, every section the core lists, nothing that
    reaches the network or runs; `to_html` writes the same text."""
    html = result._repr_html_()
    assert isinstance(html, str) and html.lstrip().startswith("<"), html[:80]
    assert len(sections) >= 3 and sections[0] == "verdict"
    for s in sections:
        assert f'id="{s}"' in html, f"section {s!r} missing"
    assert "<script" not in html.lower() and "http" not in html.lower()
    path = tmp_path / "report.html"
    assert result.to_html(path) is None
    assert path.read_text(encoding="utf-8") == html
    result.to_html(str(path))  # a str path too, over the old file
    assert path.read_text(encoding="utf-8") == html
    return html


def test_calibration_page_is_the_accepted_fit(puma, tmp_path):
    actual = pc.perturb(puma, 1e-3, 0.1 * DEG, seed=3)
    cal = pc.calibrate(puma, three_planes(actual))
    assert cal.is_calibration, cal.reason
    assert pc.Calibration.REPORT_SECTIONS == cal.REPORT_SECTIONS
    html = check_page(cal, cal.REPORT_SECTIONS, tmp_path)
    assert first_heading(html) == "Calibration accepted"
    # The start model's nominal values are on the page (the calibration keeps its inputs).
    assert "link2.a" in html and "Estimated parameters against nominal" in html


def test_incomplete_calibration_says_so_in_its_first_heading(scara, tmp_path):
    # A vertical plane cannot see the prismatic joint's vertical motion (rank-deficient fit).
    plane = pc.Plane([1.0, 0.0, 0.0], -0.45)
    q, _ = pc.place_touches(scara, plane, 20, patch=(0.3, 0.2), seed=1)
    data = pc.DataSet(3, [plane], names=["wall"])
    data.add_touches("wall", q)
    cal = pc.calibrate(scara, data)
    assert cal.termination == "rank_deficient"
    html = check_page(cal, pc.Calibration.REPORT_SECTIONS, tmp_path)
    assert first_heading(html).startswith("Incomplete calibration")
    assert "link3.d" in html.split("</header>")[0], "the reason belongs in the verdict"


def test_observability_report_page(scara, tmp_path):
    plane = pc.Plane([1.0, 0.0, 0.0], -0.45)
    q, _ = pc.place_touches(scara, plane, 20, patch=(0.3, 0.2), seed=1)
    data = pc.DataSet(3, [plane], names=["wall"])
    data.add_touches("wall", q)
    r = pc.observe(scara, data)
    html = check_page(r, pc.ObservabilityReport.REPORT_SECTIONS, tmp_path)
    assert first_heading(html).startswith("Observability: the calibration would be incomplete")
    assert "link3.d" in first_heading(html)
    # The analysis held by a calibration renders too (it keeps the calibration's inputs).
    check_page(pc.calibrate(scara, data).observability, r.REPORT_SECTIONS, tmp_path)


def test_selection_page_shows_the_guard(puma, tmp_path):
    selection, cal = pc.select_model(puma, three_planes(puma, seed=7), holdout="lopo")
    assert selection.guard is not None, selection.explanation
    assert pc.Selection.REPORT_SECTIONS == pc.Calibration.REPORT_SECTIONS
    html = check_page(selection, selection.REPORT_SECTIONS, tmp_path)
    assert first_heading(html) == "Calibration refused by the model-selection guard"
    assert "Guard: fired." in html
    # The chosen calibration alone has no selection, so no guard in its page.
    assert "Guard: fired." not in cal._repr_html_()


def test_to_html_failure_is_a_python_error_and_leaves_no_file(puma, tmp_path):
    r = pc.observe(puma, three_planes(puma, n=10))
    missing = tmp_path / "no such dir" / "report.html"
    with pytest.raises(pc.InputError, match="no such dir"):
        r.to_html(missing)
    assert not missing.parent.exists()
