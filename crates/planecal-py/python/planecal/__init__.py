"""planecal: robot kinematic calibration with planar constraints.

Thin Python bindings of the Rust crate ``planecal-core``. Every computation (kinematics,
Jacobians, observability, identification, simulation) runs in Rust; long ones release the GIL.
All quantities are SI (m, rad). Arrays are numpy ``float64``; batched functions accept
``(n,)`` for one joint vector and ``(N, n)`` for ``N`` of them.

Quick start::

    import numpy as np, planecal as pc

    nominal = pc.Model.puma560()
    actual = pc.perturb(nominal, 1e-3, np.radians(0.1), seed=1)
    planes = [pc.Plane.from_height_and_tilts(0.0, 0.0, 0.0),
              pc.Plane.from_height_and_tilts(0.3, np.radians(10), 0.0),
              pc.Plane.from_height_and_tilts(0.5, np.radians(-10), np.radians(5))]
    data = pc.DataSet(6, planes, names=["I", "II", "III"])
    for i, p in enumerate(planes):
        q, _ = pc.place_touches(actual, p, 40, seed=i)
        data.add_touches(i, q)
    cal = pc.calibrate(nominal, data)
    print(cal.termination, cal.observability.summary())

Optional plotting helpers live in :mod:`planecal.plot` (needs ``matplotlib``).
"""

from ._planecal import (
    PAPER_STUDY,
    Calibration,
    Compensation,
    DataError,
    DataSet,
    Diagnosis,
    InputError,
    JointConventions,
    Model,
    ModelError,
    NumericalError,
    ObservabilityReport,
    Plan,
    Plane,
    PlanecalError,
    SanityReport,
    Selection,
    StudyReport,
    __version__,
    calibrate,
    compensate,
    diagnose,
    observe,
    perturb,
    place_touches,
    plan,
    plan_layouts,
    plan_pool,
    predicted_accuracy,
    read_bag,
    run_scenario,
    run_study,
    sanity_checks,
    select_model,
)

__all__ = [
    "PAPER_STUDY",
    "Calibration",
    "Compensation",
    "DataError",
    "DataSet",
    "Diagnosis",
    "InputError",
    "JointConventions",
    "Model",
    "ModelError",
    "NumericalError",
    "ObservabilityReport",
    "Plan",
    "Plane",
    "PlanecalError",
    "SanityReport",
    "Selection",
    "StudyReport",
    "__version__",
    "calibrate",
    "compensate",
    "diagnose",
    "observe",
    "perturb",
    "place_touches",
    "plan",
    "plan_layouts",
    "plan_pool",
    "predicted_accuracy",
    "read_bag",
    "run_scenario",
    "run_study",
    "sanity_checks",
    "select_model",
]
