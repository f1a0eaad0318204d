"""Type stubs of the native module ``planecal._planecal`` (re-exported by ``planecal``).

Conventions
-----------
* SI units everywhere: metres and radians.
* Arrays are returned as new ``numpy.float64`` arrays. Array arguments accept anything
  ``numpy.asarray(x, dtype=float)`` accepts (lists, tuples, arrays of any numeric dtype).
* Batched functions take one joint vector ``q`` of shape ``(n,)`` or ``N`` of them, ``(N, n)``,
  and return the unbatched or batched shape accordingly.
* Errors: every failure raises a subclass of :class:`PlanecalError` (itself a ``ValueError``)
  with planecal-core's message; wrong array shapes raise :class:`DataError`.
* Long computations (batched kinematics, ``observe``, ``calibrate``, the studies, file loading,
  IK) release the GIL, so threads run them in parallel. A model or data set in use by such a
  call cannot be modified from another thread meanwhile (that raises ``RuntimeError: Already
  borrowed``); work on ``copy()``s instead.
* Results (:class:`Calibration`, :class:`StudyReport`, :class:`Selection`, …) are read-only
  objects with ``to_dict()`` (plain Python types, for JSON) and a ``repr``.
"""

from __future__ import annotations

import os
from typing import Any, Callable, ClassVar, Literal, Optional, Sequence, Tuple, TypedDict, Union, final

import numpy as np
import numpy.typing as npt

_ArrayLike = npt.ArrayLike
_FloatArray = npt.NDArray[np.float64]
_PathLike = Union[str, "os.PathLike[str]"]
_Patterns = Union[str, Sequence[str]]

__version__: str

PAPER_STUDY: str
"""The TOML text of the built-in reference study (``run_study("paper")``)."""

# ----------------------------------------------------------------------------------------------
# Errors
# ----------------------------------------------------------------------------------------------

class PlanecalError(ValueError):
    """Base class of every error planecal raises."""

class ModelError(PlanecalError):
    """The kinematic model is malformed, or a parameter name or pattern matches nothing."""

class DataError(PlanecalError):
    """Measurements, joint vectors, planes or array arguments are invalid (wrong shape,
    wrong joint count, non-finite numbers, degenerate planes, inconsistent data sets)."""

class InputError(PlanecalError):
    """Bad input in a file (URDF, model file, scenario), or a file that cannot be read/written."""

    path: Optional[str]
    """The file at fault."""
    line: int
    """1-based line of the problem, 0 when unknown."""
    field: Optional[str]
    """The key or element at fault (None for I/O failures)."""

class NumericalError(PlanecalError):
    """A numerical routine could not produce a result."""

# ----------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------

class DhRow(TypedDict, total=False):
    """One row of :meth:`Model.from_dh` in dict form."""

    name: str
    """Link name (prefix of its parameter names); default ``link{i+1}``."""
    joint: Literal["revolute", "prismatic", "fixed"]
    """Joint type, default ``"revolute"``."""
    convention: Literal["dh", "hayati"]
    """``"dh"`` (theta, d, a, alpha; default) or ``"hayati"`` (theta, a, alpha, beta; revolute)."""
    theta: float
    d: float
    a: float
    alpha: float
    beta: float
    limits: Optional[Tuple[float, float]]
    """Joint limits (rad or m); None = unlimited."""

@final
class Model:
    """A serial-arm kinematic model: ``base · link₁(q₁) · … · linkₙ(qₙ) · tool``.

    Every geometric quantity is a named parameter (``link2.theta``, ``base.z``, ``tool.x`` …)
    that is free (calibrated) or fixed. The measured point is the tool frame's origin. Models
    are mutable (``set_value``, ``set_free``); ``copy()`` makes an independent copy. Models
    compare equal when structure, values and free flags are equal, and pickle (via JSON).
    """

    @staticmethod
    def puma560(row0: Literal["d740", "a740"] = "d740", tool_d: float = 0.1, tool_a: float = 0.05) -> Model:
        """The PUMA 560 of the reference study (row 0 fixed, six joints, link 2 in Hayati form).

        ``row0`` chooses the reading of the study's ambiguous row 0 (``d0 = 0.74 m`` or
        ``a0 = 0.74 m``); ``tool_d``/``tool_a`` are the tool offsets along/off joint 6's axis (m).
        The study's 24 parameters are free.
        """
    @staticmethod
    def scara_rrp() -> Model:
        """A 3-DOF SCARA (revolute, revolute, prismatic along the vertical).
        ``link1.theta``, ``link2.theta`` and ``link3.d`` are free."""
    @staticmethod
    def from_urdf(path: _PathLike, base_link: str, tip_link: str, tool_point: Optional[_ArrayLike] = None) -> Model:
        """The chain ``base_link → tip_link`` of a URDF file.

        Each joint becomes a ``frame`` link named after the joint with parameters
        ``<joint>.x/.y/.z/.roll/.pitch/.yaw`` and, for moving joints, ``<joint>.offset``.
        ``tool_point`` is the measured point in the tip link's frame (m, default origin).
        Only the joint offsets are free. Raises :class:`InputError` (with file, line and element)
        for xacro files, unsupported joints, unknown links, etc.
        """
    @staticmethod
    def from_file(path: _PathLike) -> Model:
        """A planecal model file (``.toml`` or ``.json``; see planecal_core::io::model_file)."""
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> Model:
        """A model from TOML model-file text; ``source`` names it in error messages."""
    @staticmethod
    def from_json(text: str, source: str = "<string>") -> Model:
        """A model from JSON model-file text; ``source`` names it in error messages."""
    @staticmethod
    def from_dh(
        rows: Union[Sequence[DhRow], _ArrayLike],
        joint_types: Optional[Sequence[str]] = None,
        *,
        name: str = "dh",
        base: Optional[_ArrayLike] = None,
        tool: Optional[_ArrayLike] = None,
        free: Optional[_Patterns] = None,
        limits: Optional[Sequence[Optional[Tuple[float, float]]]] = None,
        names: Optional[Sequence[str]] = None,
    ) -> Model:
        """A model from a DH table (standard DH ``Rz(θ+q)·Tz(d+q)·Tx(a)·Rx(α)``).

        ``rows`` is either a list of dicts (:class:`DhRow`: keys ``theta, d, a, alpha`` and
        optionally ``name, joint, convention, beta, limits``; unknown keys are an error) or an
        ``(n, 4)`` array of ``theta, d, a, alpha`` with ``joint_types`` (default all revolute),
        ``limits`` and ``names`` given alongside. ``base``/``tool`` are
        ``[x, y, z, roll, pitch, yaw]`` frames (default identity). Every parameter starts
        fixed unless ``free`` patterns are given (e.g. ``"link*.*"``).
        """
    @property
    def name(self) -> str: ...
    @property
    def n_joints(self) -> int: ...
    @property
    def n_params(self) -> int:
        """Number of parameters, free and fixed (the columns of :meth:`point_jacobian`)."""
    @property
    def parameter_names(self) -> list[str]:
        """Names of all parameters in chain order."""
    @property
    def parameter_kinds(self) -> list[Literal["length", "angle"]]: ...
    @property
    def parameters(self) -> list[dict[str, Any]]:
        """Every parameter as ``{"name", "kind", "value", "free"}``."""
    @property
    def values(self) -> _FloatArray:
        """Current values of all parameters, shape ``(n_params,)`` (a copy). Assignable."""
    @values.setter
    def values(self, values: _ArrayLike) -> None: ...
    def set_values(self, values: _ArrayLike) -> None:
        """Replaces all parameter values (shape ``(n_params,)``, finite)."""
    @property
    def free(self) -> list[str]:
        """Names of the free parameters in chain order."""
    def set_free(self, patterns: _Patterns, free: bool = True) -> None:
        """Frees (or with ``free=False`` fixes) the parameters matching the patterns
        (``*`` wildcards). A pattern matching nothing raises :class:`ModelError`."""
    def set_free_only(self, patterns: _Patterns) -> None:
        """Makes exactly the parameters matching the patterns free."""
    def set_value(self, name: str, value: float) -> None: ...
    def value(self, name: str) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def joint_types(self) -> list[Literal["revolute", "prismatic"]]: ...
    @property
    def joint_limits(self) -> _FloatArray:
        """Joint limits, shape ``(n_joints, 2)`` (lower, upper; ±inf when unlimited)."""
    def within_limits(self, q: _ArrayLike) -> Union[bool, npt.NDArray[np.bool_]]:
        """Whether ``q (n,)`` lies within the joint limits, or a bool array ``(N,)`` for ``q (N, n)``."""
    def fk(self, q: _ArrayLike) -> _FloatArray:
        """Tool point: ``q (n,) → (3,)``, ``q (N, n) → (N, 3)`` (batched in parallel)."""
    def fk_pose(self, q: _ArrayLike) -> _FloatArray:
        """Tool pose as homogeneous matrices: ``(4, 4)`` or ``(N, 4, 4)``."""
    def point_jacobian(self, q: _ArrayLike, free_only: bool = False) -> _FloatArray:
        """Analytic parameter Jacobian ``∂r/∂p`` of the tool point: ``(3, n_params)`` or
        ``(N, 3, n_params)``, columns in :attr:`parameter_names` order; with
        ``free_only=True`` only the free parameters' columns (in :attr:`free` order)."""
    def projected_jacobian(self, q: _ArrayLike, direction: _ArrayLike, free_only: bool = False) -> _FloatArray:
        """Identification rows of touches, ``dᵀ ∂r/∂p`` (``direction`` = the plane normal):
        ``q (n,), direction (3,) → (n_params,)``; ``q (N, n)`` with ``direction (3,)`` or
        ``(N, 3)`` → ``(N, n_params)``; ``free_only`` as in :meth:`point_jacobian`."""
    def joint_jacobian(self, q: _ArrayLike) -> _FloatArray:
        """Geometric joint Jacobian ``(6, n_joints)`` (or ``(N, 6, n_joints)``): rows 0–2 the
        linear velocity of the tool point, rows 3–5 the angular velocity of the tool frame,
        both in the reference (base) frame."""
    def joint_axes(self, q: _ArrayLike) -> Tuple[_FloatArray, _FloatArray]:
        """World direction and a point of every joint axis at ``q (n,)``: two ``(n_joints, 3)``."""
    def ik(
        self,
        point: _ArrayLike,
        axis: Optional[_ArrayLike] = None,
        seed: Optional[_ArrayLike] = None,
        *,
        restarts: Optional[int] = None,
        tolerance: Optional[float] = None,
        max_iterations: Optional[int] = None,
        min_singular_value: Optional[float] = None,
        rng_seed: int = 0,
    ) -> Optional[_FloatArray]:
        """Numerical IK (planecal_core::ik::solve): joints ``(n,)`` that put the tool point at
        ``point`` and, if ``axis`` is given, the tool's z axis along it; within joint limits,
        from ``seed`` (default zeros) then random restarts (deterministic for ``rng_seed``).
        Returns ``None`` when no converged, non-singular solution is found. Defaults: 12
        restarts, tolerance 1e-11, 200 iterations, min singular value 0.02."""
    def to_toml(self) -> str:
        """The model as TOML model-file text (SI, exact round trip)."""
    def to_json(self) -> str:
        """The model as JSON model-file text (SI, exact round trip)."""
    def save(self, path: _PathLike) -> None:
        """Writes the model file (format by extension ``.toml``/``.json``), atomically."""
    def export_urdf(self, urdf_path: _PathLike, base_link: str, tip_link: str, out_path: _PathLike) -> None:
        """Writes a copy of the URDF this model was loaded from carrying the current values
        (only the chain's ``<origin>`` tags change; a ``planecal_tool`` link marks the tool)."""
    def copy(self) -> Model: ...
    def __copy__(self) -> Model: ...
    def __deepcopy__(self, memo: Any) -> Model: ...
    def __eq__(self, other: object, /) -> bool: ...

# ----------------------------------------------------------------------------------------------
# Planes and data
# ----------------------------------------------------------------------------------------------

@final
class Plane:
    """A plane ``nᵀx + d = 0`` with unit normal ``n`` (its side carries no meaning).
    Immutable; compares by value; picklable."""

    def __new__(cls, normal: _ArrayLike, offset: float) -> Plane:
        """From any non-zero finite normal; normal and offset are both divided by ``|normal|``."""
    @staticmethod
    def from_points(a: _ArrayLike, b: _ArrayLike, c: _ArrayLike) -> Plane:
        """The plane through three points (DataError when they are collinear)."""
    @staticmethod
    def fit(points: _ArrayLike) -> Tuple[Plane, float]:
        """Total-least-squares plane through ``points (N, 3)``, N ≥ 3: ``(plane, rms distance)``."""
    @staticmethod
    def from_height_and_tilts(h: float, ax: float, ay: float) -> Plane:
        """The study's set-up: the ``z = 0`` plane of ``Tz(h)·Rx(ax)·Ry(ay)`` (m, rad)."""
    @staticmethod
    def from_frame(frame: _ArrayLike) -> Plane:
        """The ``z = 0`` plane of a frame given as a ``(4, 4)`` homogeneous transform."""
    @property
    def normal(self) -> _FloatArray:
        """Unit normal, shape ``(3,)``."""
    @property
    def offset(self) -> float:
        """Offset ``d`` (m)."""
    def signed_distance(self, points: _ArrayLike) -> Union[float, _FloatArray]:
        """``nᵀx + d``: a point ``(3,)`` → float; points ``(N, 3)`` → ``(N,)``."""
    def project(self, points: _ArrayLike) -> _FloatArray:
        """Orthogonal projection onto the plane, ``(3,)`` or ``(N, 3)``."""
    def tangent_basis(self) -> Tuple[_FloatArray, _FloatArray]:
        """Orthonormal in-plane directions ``(u, v)`` (the chart of an estimated plane)."""
    def transformed(self, t: _ArrayLike) -> Plane:
        """The same plane in another frame: if ``x_new = T·x_old`` (``T`` 4 × 4), the plane in ``x_new``."""

@final
class DataSet:
    """Touches (a joint reading on a plane) and point measurements (a joint reading with a
    measured tool point). Planes are known, or estimated together with the robot."""

    def __new__(
        cls,
        n_joints: int,
        planes: Sequence[Plane],
        names: Optional[Sequence[str]] = None,
        estimated: Union[None, bool, Sequence[bool]] = None,
    ) -> DataSet:
        """``names`` default ``plane0, plane1, …``; ``estimated`` one flag for all planes or
        one per plane (default: all known). An estimated plane's value is its initial guess."""
    def add_touches(self, plane: Union[int, str], q: _ArrayLike, joints: Optional[JointConventions] = None) -> None:
        """Adds touches of one plane (index or name): ``q (n,)`` or ``(N, n)``, converted from the
        log's conventions by ``joints`` if given. All rows are validated first; on error nothing
        is added."""
    def add_points(self, q: _ArrayLike, targets: _ArrayLike, joints: Optional[JointConventions] = None) -> None:
        """Adds point measurements: ``q (n,)`` with ``targets (3,)``, or ``q (N, n)`` with
        ``targets (N, 3)``; ``q`` converted by ``joints`` if given."""
    @property
    def n_joints(self) -> int: ...
    @property
    def n_touches(self) -> int: ...
    @property
    def n_points(self) -> int: ...
    @property
    def n_rows(self) -> int:
        """Residual rows: one per touch, three per point."""
    @property
    def planes(self) -> list[Plane]: ...
    def set_planes(self, planes: Sequence[Plane]) -> None:
        """Replaces the planes (same count), keeping names and estimated flags."""
    @property
    def plane_names(self) -> list[str]: ...
    @property
    def estimated(self) -> list[bool]: ...
    @property
    def touches_per_plane(self) -> list[int]: ...
    def add_gauge(
        self,
        name: str,
        faces: Tuple[Union[int, str], Union[int, str]],
        separation: float,
        tolerance: Optional[float] = None,
    ) -> None:
        """Ties two planes (indices or names) as the parallel faces of a gauge block
        ``separation`` (m) apart: the first face carries the pose (its normal out of the block),
        the second is it moved by the separation. ``tolerance`` (m, ±) enters the reports only."""
    @property
    def gauges(self) -> list[dict[str, Any]]:
        """The gauge blocks: ``{name, faces, separation, tolerance}`` (faces as plane indices, m)."""
    def touches(self) -> Tuple[npt.NDArray[np.int64], _FloatArray]:
        """``(plane index per touch (N,), joint readings (N, n))``."""
    def points(self) -> Tuple[_FloatArray, _FloatArray]:
        """``(joint readings (M, n), measured points (M, 3))``."""
    def subset(self, touches: Sequence[int], points: Optional[Sequence[int]] = None) -> DataSet:
        """A data set with only the chosen touches and points (e.g. for hold-out validation)."""
    def copy(self) -> DataSet: ...
    def __copy__(self) -> DataSet: ...
    def __deepcopy__(self, memo: Any) -> DataSet: ...

# ----------------------------------------------------------------------------------------------
# Observability and calibration
# ----------------------------------------------------------------------------------------------

class LostDirection(TypedDict):
    parameter: str
    """The unknown held fixed."""
    kind: Literal["redundant", "gauge", "scale", "missing_reference", "unobservable"]
    """``redundant``: no tool motion (harmless); ``gauge``: a choice of frame; ``scale``: a
    uniform scaling; ``missing_reference``: a robot parameter moved against an estimated plane;
    ``unobservable``: a tool motion these measurements cannot see (the last three: calibration
    incomplete). See docs/observability.md."""
    description: str
    """The lost direction in words."""
    combination: dict[str, float]
    """The lost direction as ``{unknown: coefficient}`` (SI), largest first."""
    tool_motion: float
    """Checked tool motion ‖J_tool v‖ / (‖J_tool‖·‖v‖) of the direction."""

class Check(TypedDict):
    name: str
    passed: bool
    message: str

class ResidualStats(TypedDict):
    name: str
    """Plane name, or ``"points"``."""
    count: int
    rms: float
    """Root mean square (m); for points, of the error norms."""
    max: float
    """Largest absolute value (m)."""

class Outlier(TypedDict):
    touch: int
    residual: float
    weight: float
    dropped: bool

@final
class ObservabilityReport:
    """What a data set can identify: SVD of the column-scaled identification Jacobian, the
    identifiable set, the lost directions in words, the paper's conditions, indices O1–O5."""

    @property
    def scaling(self) -> Literal["si", "unit_columns"]: ...
    @property
    def columns(self) -> list[str]:
        """Unknowns: free parameters, then ``<plane>.tilt_u/.tilt_v/.d`` of estimated planes."""
    @property
    def rows(self) -> int: ...
    @property
    def singular_values(self) -> _FloatArray:
        """Singular values of the scaled Jacobian, non-increasing."""
    @property
    def rank_tolerance(self) -> float: ...
    @property
    def rank(self) -> int: ...
    @property
    def condition_number(self) -> float:
        """σ₁/σ_min of the identifiable unknowns."""
    @property
    def condition_number_all(self) -> float:
        """σ₁/σ_L of all unknowns (inf when rank-deficient)."""
    @property
    def identifiable(self) -> list[str]: ...
    @property
    def identifiable_indices(self) -> list[int]: ...
    @property
    def lost(self) -> list[LostDirection]: ...
    @property
    def checks(self) -> list[Check]: ...
    @property
    def indices(self) -> dict[str, float]:
        """``{"o1", …, "o5"}`` of the identifiable set."""
    @property
    def full_rank(self) -> bool: ...
    @property
    def has_unobservable(self) -> bool: ...
    @property
    def length_reference(self) -> dict[str, Any]:
        """What fixes the robot's size: ``{scale_lost, references, gauges, fixes}``; when the
        scale is lost each fix (``kind`` known_plane | known_length | gauge_block) carries its
        ``predicted`` tool-point accuracy ``{mean, p95}`` (m)."""
    def summary(self) -> str:
        """A few lines for people (also ``str(report)``)."""
    def to_json(self) -> str:
        """The report as JSON (non-finite numbers become null)."""
    def to_dict(self) -> dict[str, Any]:
        """The report as plain Python types, the shape of :meth:`to_json` (non-finite numbers None)."""
    REPORT_SECTIONS: ClassVar[tuple[str, ...]]
    """Ids of the report page's sections (``<section id=…>``; the verdict is a ``<header>``), in page order."""
    def _repr_html_(self) -> str:
        """The HTML report page (verdict, inputs, observability), as ``planecal observe
        --report-html`` writes it: self-contained, inline SVG, no script. Jupyter shows it."""
    def to_html(self, path: _PathLike) -> None:
        """Writes :meth:`_repr_html_` to ``path`` atomically (all of it, or the old file on failure)."""

def observe(
    model: Model,
    data: DataSet,
    scaling: Literal["si", "unit_columns", "unit"] = "si",
    rank_tolerance: float = 1e-8,
    prefer: Optional[Sequence[str]] = None,
) -> ObservabilityReport:
    """Observability of the model's free parameters (and the estimated planes) from ``data``,
    at the model's current values. ``scaling="si"`` keeps columns in m/rad (the paper's
    condition numbers), ``"unit_columns"`` (old spelling ``"unit"``) scales them to unit norm. ``prefer`` lists unknowns to keep
    first when choosing the identifiable set."""

@final
class Calibration:
    """The result of :func:`calibrate`. Only ``termination == "converged"``
    (``is_calibration``) is a calibration to use."""

    @property
    def termination(self) -> Literal["converged", "iteration_cap", "rank_deficient", "diverged"]: ...
    @property
    def reason(self) -> Optional[str]:
        """Why it ended, in words (None for the iteration cap)."""
    @property
    def is_calibration(self) -> bool: ...
    @property
    def iterations(self) -> int: ...
    @property
    def cost_history(self) -> _FloatArray:
        """Cost ½Σwr² after each accepted step of the last LM run."""
    @property
    def model(self) -> Model:
        """The calibrated model (a new copy at each access)."""
    @property
    def values(self) -> dict[str, float]:
        """All parameter values after the fit, by name (SI)."""
    @property
    def planes(self) -> list[Plane]:
        """Planes after the fit (known ones unchanged)."""
    @property
    def plane_names(self) -> list[str]: ...
    @property
    def estimated(self) -> list[str]:
        """Unknowns that were estimated."""
    @property
    def fixed(self) -> dict[str, str]:
        """Unknowns held fixed, with the reason."""
    @property
    def observability(self) -> ObservabilityReport:
        """The analysis (at the start) that chose the estimated set."""
    @property
    def residuals_before(self) -> list[ResidualStats]: ...
    @property
    def residuals_after(self) -> list[ResidualStats]: ...
    @property
    def sigma(self) -> Optional[float]:
        """Estimated measurement noise σ̂ (m); None without residual degrees of freedom."""
    @property
    def covariance(self) -> Optional[_FloatArray]:
        """σ̂²(JᵀJ)⁻¹ of the estimated unknowns, ``(k, k)`` in :attr:`covariance_names` order."""
    @property
    def covariance_names(self) -> list[str]: ...
    @property
    def std_dev(self) -> dict[str, float]: ...
    @property
    def correlated(self) -> list[Tuple[str, str, float]]:
        """Pairs with |correlation| ≥ 0.9, strongest first."""
    @property
    def outliers(self) -> list[Outlier]: ...
    def predicted_point_covariance(self, q: _ArrayLike) -> _FloatArray:
        """Predicted covariance of the tool point from the parameter covariance:
        ``(3, 3)`` or ``(N, 3, 3)``. NumericalError without uncertainty."""
    def to_json(self) -> str:
        """The calibration as JSON (without the model; non-finite numbers become null)."""
    def to_dict(self) -> dict[str, Any]:
        """The calibration as plain Python types, the shape of :meth:`to_json` (non-finite numbers None)."""
    REPORT_SECTIONS: ClassVar[tuple[str, ...]]
    """Ids of the report page's sections (``<section id=…>``; the verdict is a ``<header>``), in page order."""
    def _repr_html_(self) -> str:
        """The HTML report page, as ``planecal calibrate --report-html`` writes it (the start
        model and data set are kept for it): self-contained, inline SVG, no script. A refused or
        incomplete fit says so, with the reason, in its first heading. Jupyter shows it."""
    def to_html(self, path: _PathLike) -> None:
        """Writes :meth:`_repr_html_` to ``path`` atomically (all of it, or the old file on failure)."""

def calibrate(
    model: Model,
    data: DataSet,
    loss: Literal["squared", "huber", "cauchy"] = "squared",
    k: Optional[float] = None,
    drop_beyond: Optional[float] = None,
    *,
    outlier_threshold: float = 3.0,
    scaling: Literal["si", "unit_columns", "unit"] = "si",
    rank_tolerance: float = 1e-8,
    prefer: Optional[Sequence[str]] = None,
    max_iterations: Optional[int] = None,
    cost_tolerance: Optional[float] = None,
    step_tolerance: Optional[float] = None,
    gradient_tolerance: Optional[float] = None,
    max_length_change: Optional[float] = None,
    max_angle_change: Optional[float] = None,
) -> Calibration:
    """Levenberg–Marquardt identification of the model's free parameters (and the estimated
    planes) from ``data``, starting at the model's values.

    The observability analysis at the start fixes what the data cannot identify; a lost
    direction that moves the tool makes the result ``rank_deficient``. Robust losses run IRLS
    with tuning constant ``k`` (defaults: Huber 1.345, Cauchy 2.385); ``drop_beyond`` (robust
    losses only) drops touches whose standardized residual exceeds it and refits. LM settings
    default to planecal-core's (100 iterations, tolerances 1e-14/1e-12/1e-12, run-away limits
    0.25 m / 0.7 rad).
    """

# ----------------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------------

def perturb(model: Model, length: float, angle: float, *, seed: int = 0, params: Optional[_Patterns] = None) -> Model:
    """A copy of ``model`` with the chosen parameters (default: the free ones) moved by
    uniform draws within ±``length`` (m) or ±``angle`` (rad) by kind: an "actual" robot."""

def place_touches(
    actual: Model,
    plane: Plane,
    n: int,
    *,
    patch: Optional[Tuple[float, float]] = None,
    max_tilt: Optional[float] = None,
    roughness: Optional[float] = None,
    constrain_axis: bool = True,
    attempts_per_touch: Optional[int] = None,
    seed: int = 0,
) -> Tuple[_FloatArray, _FloatArray]:
    """Places ``n`` touches of ``actual`` on ``plane`` by IK: ``(joints (n, n_joints), points (n, 3))``.

    Points are drawn on a ``patch`` (m, default 0.8 × 1.0) centred on the foot of the first joint
    axis, the tool axis tilted up to ``max_tilt`` (rad, default 30°) from the normal (arms with
    5+ joints, when ``constrain_axis``), the plane rough by ±``roughness`` (m, default 10 µm).
    DataError when the arm cannot reach enough of the patch. Deterministic for ``seed``.
    """

class Cell(TypedDict):
    setup: str
    noise: str
    touches: int
    runs: int
    calibrated: int
    rank_deficient: int
    diverged: int
    mean_error: float
    max_error: float
    rejected_mean_error: float
    uncalibrated_mean: float
    rank: int
    unknowns: int
    condition_number: float

class Run(TypedDict):
    setup: str
    noise: str
    repetition: int
    touches: int
    status: str
    mean_error: float
    max_error: float
    uncalibrated_mean: float
    rank: int
    unknowns: int
    condition_number: float

_StudyKey = Literal["scenario", "repetitions", "seed", "table", "figure", "runs", "paper"]

@final
class StudyReport:
    """The report of :func:`run_study` / :func:`run_scenario`. Cells and runs are dicts
    (NaN where a cell has no calibrated run); ``report["table"]`` reads an attribute as before."""

    @property
    def scenario(self) -> str: ...
    @property
    def repetitions(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def table(self) -> list[Cell]:
        """Set-up × noise at the full touch count."""
    @property
    def figure(self) -> list[Cell]:
        """Figure set-up × touch count × noise."""
    @property
    def runs(self) -> list[Run]: ...
    @property
    def paper(self) -> Optional[dict[str, Any]]:
        """The paper's values from the scenario (table4_mm, diverges, noise_mm, condition_number)."""
    def to_dict(self) -> dict[str, Any]:
        """The report as plain Python types (NaN kept as float nan)."""
    def __getitem__(self, key: _StudyKey, /) -> Any: ...

def run_study(
    name: str = "paper",
    seeds: Optional[int] = None,
    *,
    seed: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> StudyReport:
    """Runs a built-in study (``"paper"``) in parallel. ``seeds`` overrides the repetitions per
    set-up (the CLI's ``--seeds``), ``seed`` the base RNG seed. ``progress(done, total)`` is
    called after each repetition (from worker threads; an exception it raises is re-raised at
    the end). Errors are in m; NaN where a cell has no calibrated run."""

def run_scenario(
    path: _PathLike,
    seeds: Optional[int] = None,
    *,
    seed: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> StudyReport:
    """Runs a scenario file (TOML, same format as the built-in ``PAPER_STUDY``)."""

def select_model(
    model: Model,
    data: DataSet,
    candidates: Optional[Sequence[Sequence[str]]] = None,
    holdout: Literal["kfold", "lopo"] = "kfold",
    folds: int = 10,
    seed: int = 0,
    predict_at: Optional[_ArrayLike] = None,
    touch_poses: Optional[Sequence[Optional[str]]] = None,
    *,
    loss: Literal["squared", "huber", "cauchy"] = "squared",
    k: Optional[float] = None,
    drop_beyond: Optional[float] = None,
    outlier_threshold: float = 3.0,
    scaling: Literal["si", "unit_columns", "unit"] = "si",
    rank_tolerance: float = 1e-8,
    prefer: Optional[Sequence[str]] = None,
    max_iterations: Optional[int] = None,
    cost_tolerance: Optional[float] = None,
    step_tolerance: Optional[float] = None,
    gradient_tolerance: Optional[float] = None,
    max_length_change: Optional[float] = None,
    max_angle_change: Optional[float] = None,
) -> tuple[Selection, Calibration]:
    """Held-out model selection over candidate parameter sets, small to large (default: joint
    offsets → + tool point → + link lengths → the model's free set), on touches, points or both.
    k-fold folds are over poses: ``touch_poses`` gives one label (or None) per touch, equal
    labels share a pose; each point is a pose. Returns the report (scores per candidate and
    plane, the choice, its explanation, ``votes``: how each hold-out judged the chosen set,
    predicted accuracy at ``predict_at`` joint configurations or over the workspace, and
    ``guard``: a reason not to ship the model, or None) and the chosen calibration. The
    keyword-only fit options are :func:`calibrate`'s and apply to every fit of the selection."""

@final
class Selection:
    """The held-out choice of :func:`select_model` (its nested records are dicts, the shape of
    its JSON form; non-finite numbers None). ``selection["guard"]`` reads an attribute as
    before."""

    @property
    def folds(self) -> dict[str, Any]:
        """How measurements were held out: ``{"type": "k_fold", "k": …, "seed": …}`` or
        ``{"type": "leave_one_plane_out"}``."""
    @property
    def scores(self) -> list[dict[str, Any]]:
        """Scores, nominal first, then the candidates in the given order."""
    @property
    def chosen(self) -> int:
        """Index into :attr:`scores` of the chosen candidate (0 = nominal)."""
    @property
    def predicted(self) -> Optional[dict[str, Any]]:
        """Predicted accuracy of the chosen calibration."""
    @property
    def guard(self) -> Optional[str]:
        """Why no calibrated model should be shipped; None when the guard did not fire."""
    @property
    def votes(self) -> list[dict[str, Any]]:
        """The hold-outs' votes on the chosen candidate (empty when nominal is chosen)."""
    @property
    def explanation(self) -> list[str]: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __getitem__(self, key: str, /) -> Any: ...
    REPORT_SECTIONS: ClassVar[tuple[str, ...]]
    """Ids of the report page's sections (``<section id=…>``; the verdict is a ``<header>``), in page order."""
    def _repr_html_(self) -> str:
        """The HTML report page of the chosen fit with the scores and the guard, as ``planecal
        calibrate --select --report-html`` writes it. Jupyter shows it."""
    def to_html(self, path: _PathLike) -> None:
        """Writes :meth:`_repr_html_` to ``path`` atomically (all of it, or the old file on failure)."""

def compensate(
    nominal: Model,
    calibrated: Model,
    points: _ArrayLike,
    axes: Optional[_ArrayLike] = None,
    home: Optional[_ArrayLike] = None,
) -> Compensation:
    """Joints that put the calibrated tool on each target point (N, 3) (with the tool axis
    along ``axes`` if given), found on the nominal solution's branch, and the corrected targets
    for a controller that uses the nominal model."""

@final
class Compensation:
    """The result of :func:`compensate`, one row per target; NaN where a target could not be
    compensated. ``c["joints"]`` reads an attribute as before."""

    @property
    def joints(self) -> _FloatArray:
        """(N, n) joints for the calibrated robot."""
    @property
    def nominal_joints(self) -> _FloatArray:
        """(N, n) joints the nominal model would command."""
    @property
    def corrected_points(self) -> _FloatArray:
        """(N, 3) corrected tool points for a controller using the nominal model."""
    @property
    def corrected_axes(self) -> _FloatArray:
        """(N, 3) corrected tool axes (NaN where the target constrains no axis)."""
    @property
    def residual(self) -> _FloatArray:
        """(N,) remaining position error of the calibrated model (m)."""
    @property
    def problems(self) -> list[Optional[str]]:
        """Why a target was not compensated, or None, per target."""
    def to_dict(self) -> dict[str, Any]:
        """Plain Python types: arrays as nested lists."""
    def __getitem__(self, key: Literal["joints", "nominal_joints", "corrected_points", "corrected_axes", "residual", "problems"], /) -> Any: ...

class _JointConventionDict(TypedDict, total=False):
    sign: float
    scale: float
    offset: float
    unit: Literal["rad", "deg", "m", "mm"]

@final
class JointConventions:
    """A log's joint conventions for one model: ``q_model = sign·scale·u·q_log + offset``, with
    ``u`` the SI factor of the joint's ``unit`` (SI when not given) and ``offset`` in deg for a
    revolute joint, mm for a prismatic one (the format of ``planecal calibrate --joints``)."""
    def __new__(cls, model: Model, joints: dict[str, _JointConventionDict]) -> JointConventions:
        """``{joint: {"sign": -1, "scale": 1.0, "offset": 90.0, "unit": "deg"}}``, every key
        optional; a joint the model lacks, a sign other than ±1, a zero scale or an unknown
        unit raises :class:`InputError` naming the joint and key."""
    @staticmethod
    def load(path: _PathLike, model: Model) -> JointConventions:
        """Loads a conventions file (TOML); errors name file, line and key."""
    def apply(self, q: _ArrayLike) -> _FloatArray:
        """Model joint values from logged ones: ``q (n,)`` or ``(N, n)`` → the same shape."""
    def declarations(self) -> list[str]:
        """The conventions-file lines of the entries that differ from the identity."""

def diagnose(model: Model, data: DataSet) -> Diagnosis:
    """Tests the cheap convention hypotheses (each joint reversed, ±90°/180° zero offsets, a
    column in degrees declared rad, mm declared m) by the residual RMS after the best base
    registration; never applies one."""

@final
class Diagnosis:
    """The result of :func:`diagnose` (nested records are dicts, the shape of its JSON form;
    non-finite numbers None). ``d["finding"]`` reads an attribute as before."""

    @property
    def rule(self) -> str: ...
    @property
    def readings(self) -> int:
        """The readings scored: all, or a spread sample of about 2000 of a large log."""
    @property
    def declared_rms(self) -> Optional[float]:
        """Residual RMS of the log as declared (m)."""
    @property
    def declared_residuals(self) -> list[ResidualStats]: ...
    @property
    def trials(self) -> list[dict[str, Any]]:
        """Every hypothesis tested: ``hypothesis``, ``description``, ``rms``, ``residuals``,
        ``verdict`` — finding, equivalent, ambiguous, indistinguishable, rejected —
        ``reason``, ``declaration`` (the conventions-file lines)."""
    @property
    def finding(self) -> Optional[int]:
        """Index into :attr:`trials` of the finding, or None."""
    @property
    def not_tested(self) -> list[str]: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __getitem__(self, key: str, /) -> Any: ...

def sanity_checks(
    model: Model,
    data: DataSet,
    calibration: Optional[Calibration] = None,
    *,
    loss: Literal["squared", "huber", "cauchy"] = "squared",
    k: float = 3.0,
) -> SanityReport:
    """Readings outside the joint limits, repeated rows, and for a calibration
    (made with ``loss``) touches beyond k·σ̂ under the squared loss and near-degenerate
    estimated directions (|correlation| ≥ 0.99, 1σ ≥ 1 mm or ≥ 0.1°)."""

@final
class SanityReport:
    """The result of :func:`sanity_checks` (the shape of the CLI's ``--json``).
    ``r["data"]`` reads an attribute as before."""

    @property
    def data(self) -> dict[str, Any]:
        """``{"outside_limits": [...], "duplicates": [...]}``."""
    @property
    def fit(self) -> Optional[dict[str, Any]]:
        """``{"k", "large_residuals", "degenerate"}`` with a calibration, else None."""
    def to_dict(self) -> dict[str, Any]: ...
    def __getitem__(self, key: Literal["data", "fit"], /) -> Any: ...

# ----------------------------------------------------------------------------------------------
# Planning a calibration
# ----------------------------------------------------------------------------------------------

class Accuracy(TypedDict):
    """Predicted 1σ tool-point error over the task region (m): at each task configuration the
    RMS length of the error, then its mean and 95th percentile over the configurations."""

    mean: float
    p95: float

class Search(TypedDict):
    """How the exchange went: the criterion (lower is better) of the greedy start and of the
    selection returned, and the number of exchange runs."""

    greedy: float
    best: float
    starts: int

@final
class Plan:
    """A planned calibration (:func:`plan`): the touches to make in program order, the accuracy
    they predict, and the same figures for a random selection of the same budget."""

    @property
    def identifiable(self) -> list[str]:
        """Names of the identifiable unknowns, which the selection keeps."""
    @property
    def rank(self) -> int: ...
    @property
    def condition(self) -> float:
        """Condition number of the planned data's identifiable set."""
    @property
    def predicted(self) -> Accuracy: ...
    @property
    def random(self) -> Accuracy:
        """The accuracy of a random selection of the same budget from the same pool (its numbers
        None when it leaves an identifiable direction undetermined)."""
    @property
    def random_condition(self) -> float: ...
    @property
    def pool_size(self) -> int:
        """Reachable candidates in the pool."""
    @property
    def rejected(self) -> int:
        """Candidates rejected by the IK (unreachable, beyond a limit or near-singular)."""
    @property
    def search(self) -> Search: ...
    @property
    def joints(self) -> _FloatArray:
        """Joint targets of the touches, shape ``(N, n)`` (rad, m)."""
    @property
    def touch_planes(self) -> list[int]:
        """Plane index of each touch, into :attr:`plane_names`."""
    @property
    def approach(self) -> _FloatArray:
        """Approach direction of each touch, shape ``(N, 3)``: unit, into the plane, base frame."""
    @property
    def plane_names(self) -> list[str]: ...
    @property
    def observability(self) -> ObservabilityReport:
        """Observability of the planned data (says when the scale or a direction is lost)."""
    def data_set(self) -> DataSet:
        """The planned touches as a data set (joint targets as readings)."""
    def write_program(
        self,
        path: _PathLike,
        conventions: Optional[JointConventions] = None,
        angle: Literal["deg", "rad"] = "deg",
        length: Literal["mm", "m"] = "mm",
    ) -> None:
        """Writes the touch program atomically: a CSV in the touch-log format ``calibrate``
        reads back (columns ``target``, ``plane``, one per joint, ``approach_x/y/z``), joints in
        the controller's ``conventions`` when given."""
    def to_dict(self) -> dict[str, Any]: ...
    def __getitem__(self, key: str, /) -> Any: ...

def plan(
    model: Model,
    planes: Sequence[Plane],
    names: Optional[Sequence[str]] = None,
    estimated: Union[None, bool, Sequence[bool]] = None,
    *,
    budget: Optional[int] = None,
    pool: Optional[int] = None,
    criterion: Optional[Literal["i_optimal", "d_optimal"]] = None,
    noise: Optional[float] = None,
    roughness: Optional[float] = None,
    patch: Optional[Tuple[float, float]] = None,
    max_tilt: Optional[float] = None,
    constrain_axis: Optional[bool] = None,
    min_singular_value: Optional[float] = None,
    task_samples: Optional[int] = None,
    task_joints: Optional[_ArrayLike] = None,
    task_points: Optional[_ArrayLike] = None,
    restarts: Optional[int] = None,
    seed: Optional[int] = None,
) -> Plan:
    """Plans the calibration of the model's free parameters on ``planes`` (named and estimated
    as :class:`DataSet` takes them): a pool of ``pool`` reachable candidates per plane, ``budget``
    touches selected by an exchange algorithm on ``criterion`` (default ``"i_optimal"``: the mean
    predicted tool-point error over the task region), their predicted accuracy beside a random
    selection. Options left None keep the core's defaults (budget 60, pool 1000, noise 50 µrad,
    roughness 10 µm, 400 task configurations from the joint limits; at most one of
    ``task_samples``, ``task_joints (N, n)``, ``task_points (N, 3)``)."""

class LayoutRank(TypedDict):
    """A plate layout's place in the ranking of :func:`plan_layouts`."""

    name: str
    plan: Optional[Plan]
    rejected: Optional[str]

def plan_layouts(
    model: Model,
    layouts: Sequence[Tuple[str, Sequence[Plane]]],
    names: Optional[Sequence[str]] = None,
    estimated: Union[None, bool, Sequence[bool]] = None,
    *,
    budget: Optional[int] = None,
    pool: Optional[int] = None,
    criterion: Optional[Literal["i_optimal", "d_optimal"]] = None,
    noise: Optional[float] = None,
    roughness: Optional[float] = None,
    patch: Optional[Tuple[float, float]] = None,
    max_tilt: Optional[float] = None,
    constrain_axis: Optional[bool] = None,
    min_singular_value: Optional[float] = None,
    task_samples: Optional[int] = None,
    task_joints: Optional[_ArrayLike] = None,
    task_points: Optional[_ArrayLike] = None,
    restarts: Optional[int] = None,
    seed: Optional[int] = None,
) -> list[LayoutRank]:
    """Plans every layout ``(name, planes)`` with the same options (``names`` and ``estimated``
    apply to every layout) and ranks them: accepted layouts by predicted mean error, best
    first, then the rejected ones with the reason."""

class PlanPool(TypedDict):
    """The candidate pool of a plan (:func:`plan_pool`)."""

    joints: _FloatArray
    planes: list[int]
    approach: _FloatArray
    rows: _FloatArray
    identifiable: list[str]

def plan_pool(
    model: Model,
    planes: Sequence[Plane],
    names: Optional[Sequence[str]] = None,
    estimated: Union[None, bool, Sequence[bool]] = None,
    *,
    pool: Optional[int] = None,
    noise: Optional[float] = None,
    roughness: Optional[float] = None,
    patch: Optional[Tuple[float, float]] = None,
    max_tilt: Optional[float] = None,
    constrain_axis: Optional[bool] = None,
    min_singular_value: Optional[float] = None,
    seed: Optional[int] = None,
) -> PlanPool:
    """The candidates :func:`plan` draws with the same options, for an outside optimiser:
    ``joints (N, n)``, ``planes``, ``approach (N, 3)`` and ``rows (N, k)``, each candidate's
    information row on the pool's identifiable set (divided by the touch's own standard
    deviation: the information of a selection S is ``rows[S].T @ rows[S]``)."""

def predicted_accuracy(
    model: Model,
    data: DataSet,
    *,
    noise: Optional[float] = None,
    roughness: Optional[float] = None,
    task_samples: Optional[int] = None,
    task_joints: Optional[_ArrayLike] = None,
    task_points: Optional[_ArrayLike] = None,
    seed: Optional[int] = None,
) -> Accuracy:
    """The a-priori accuracy of calibrating the model's free parameters from the touches of
    ``data`` (the prediction :func:`plan` uses), over the task region."""

class _BagTouch(TypedDict):
    event: int
    time: float
    plane: int
    q: list[float]
    bound: list[float]
    method: Literal["settled", "interpolated"]

class _BagRefused(TypedDict):
    event: int
    time: float
    reason: str

class _BagReport(TypedDict):
    bag: str
    storage: Literal["mcap", "sqlite3"]
    joint_states: str
    touch_source: str
    plane_source: str
    joint_messages: int
    events: int
    touches: list[_BagTouch]
    refused: list[_BagRefused]
    notes: list[str]
    summary: str

def read_bag(
    model: Model,
    planes: _PathLike,
    bag: _PathLike,
    *,
    touch: str,
    joint_states: str = "/joint_states",
    plane: Optional[str] = None,
    conventions: Optional[JointConventions] = None,
    max_timing_error: Optional[float] = None,
    max_gap: Optional[float] = None,
    max_skew: Optional[float] = None,
) -> Tuple[DataSet, _BagReport]:
    """Reads the touches of a ROS 2 recording (a rosbag2 folder, or one ``.mcap`` or ``.db3``
    file) against ``model`` and the planes file: the same :class:`DataSet` a touch log gives,
    and the extraction report (events found, touches kept with their reading method and
    timing bound, touches refused with the reason). ``touch``: ``"topic:/planecal/touch"``,
    ``"io:/io_states:pin=4"`` or ``"wrench:/ft_sensor/wrench:fz>15"`` (N); ``plane``:
    ``"topic:/planecal/plane"`` or ``"gap:SECONDS"`` (default: the event's text). SI units:
    ``max_timing_error`` in rad, times in s (since the epoch in the report). Raises
    :class:`InputError` naming the file, topic and time of a bad recording."""
