"""The exception hierarchy and error mapping: every failure is a PlanecalError with the core's
message, wrong shapes are DataErrors, nothing panics into the interpreter."""

from __future__ import annotations

import numpy as np
import pytest

import planecal as pc
from conftest import paper_study_with_repetitions


def test_hierarchy():
    assert issubclass(pc.PlanecalError, ValueError)
    for cls in (pc.ModelError, pc.DataError, pc.InputError, pc.NumericalError):
        assert issubclass(cls, pc.PlanecalError)
        assert cls.__module__ == "planecal"
        assert cls.__doc__


def test_shape_errors_name_the_expected_shape(puma):
    for bad in (np.zeros(5), np.zeros((3, 7)), np.zeros((2, 3, 6)), np.zeros(())):
        for f in (puma.fk, puma.fk_pose, puma.point_jacobian, puma.joint_jacobian):
            with pytest.raises(pc.DataError, match=r"q must have shape \(6,\) or \(N, 6\)"):
                f(bad)
    with pytest.raises(pc.DataError, match="expected an array of numbers"):
        puma.fk("abc")
    with pytest.raises(pc.DataError, match="expected an array of numbers"):
        puma.fk([[0, 0, 0, 0, 0, 0], [0, 0]])  # ragged
    with pytest.raises(pc.DataError, match=r"values must have shape \(40,\)"):
        puma.set_values(np.zeros(3))
    with pytest.raises(pc.DataError, match=r"point must have shape \(3,\)"):
        puma.ik([0.0, 0.0])


def test_non_finite_values_are_data_errors(puma):
    q = np.zeros(6)
    q[2] = np.nan
    with pytest.raises(pc.DataError, match="not finite"):
        puma.fk(q)
    with pytest.raises(pc.DataError, match="not finite"):
        puma.fk(np.stack([np.zeros(6), q]))
    with pytest.raises(pc.DataError, match="not finite"):
        puma.point_jacobian(np.stack([np.zeros(6), q]))
    with pytest.raises(pc.DataError, match="not finite"):
        puma.set_value("link2.a", np.inf)
    v = puma.values
    v[0] = np.nan
    with pytest.raises(pc.DataError, match="not finite"):
        puma.values = v


def test_model_errors(puma):
    with pytest.raises(pc.ModelError, match="unknown parameter `link9.a`"):
        puma.value("link9.a")
    with pytest.raises(pc.ModelError, match="unknown parameter"):
        puma.set_free("nothing.*")
    with pytest.raises(pc.ModelError, match="row0"):
        pc.Model.puma560(row0="x")
    with pytest.raises(pc.ModelError, match="two links are named"):
        pc.Model.from_dh(np.zeros((2, 4)), names=["a", "a"])
    with pytest.raises(pc.ModelError, match="unknown joint type"):
        pc.Model.from_dh(np.zeros((1, 4)), ["spherical"])
    with pytest.raises(pc.DataError, match=r"\(n, 4\)"):
        pc.Model.from_dh(np.zeros((2, 3)))


def test_input_errors_carry_file_line_and_field(tmp_path):
    bad = tmp_path / "arm.toml"
    bad.write_text('name = "x"\nunits = { length = "furlong", angle = "deg" }\n')
    with pytest.raises(pc.InputError) as e:
        pc.Model.from_file(bad)
    assert str(bad) in str(e.value) and e.value.path == str(bad)
    assert e.value.line >= 1 and e.value.field
    missing = tmp_path / "missing.toml"
    with pytest.raises(pc.InputError, match="missing.toml") as e:
        pc.Model.from_file(missing)
    assert e.value.path == str(missing) and e.value.line == 0
    with pytest.raises(pc.InputError, match="extension"):
        pc.Model.from_file(tmp_path / "arm.yaml")
    urdf = tmp_path / "r.urdf"
    urdf.write_text('<robot name="r"><link name="a"/><link name="b"/>\n<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>')
    with pytest.raises(pc.InputError, match="nope"):
        pc.Model.from_urdf(urdf, "a", "nope")
    with pytest.raises(pc.InputError):
        pc.run_scenario(tmp_path / "nothing.toml")
    sc = tmp_path / "s.toml"
    sc.write_text(paper_study_with_repetitions(0))
    with pytest.raises(pc.InputError, match="repetitions") as e:
        pc.run_scenario(sc)
    assert e.value.field == "repetitions" and e.value.line > 0


def test_numerical_error_without_uncertainty():
    # Exactly as many rows as unknowns: no residual degrees of freedom, no covariance.
    m = pc.Model.scara_rrp()
    m.set_free_only("link3.d")
    d = pc.DataSet(3, [pc.Plane([0, 0, 1], -0.2)])
    d.add_touches(0, [0.1, 0.2, 0.1])
    cal = pc.calibrate(m, d)
    assert cal.covariance is None and cal.sigma is None and cal.std_dev == {}
    with pytest.raises(pc.NumericalError, match="uncertainty"):
        cal.predicted_point_covariance([0.1, 0.2, 0.1])


def test_type_errors_for_wrong_objects(puma):
    with pytest.raises(TypeError):
        pc.observe(puma, "not a data set")
    with pytest.raises(TypeError):
        pc.DataSet(6, [1, 2, 3])
