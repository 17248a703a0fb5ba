"""``geoswim.simulate``: net displacement, BVI, corrected BVI, cost and efficiency of a gait."""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional, Union

import numpy as np

from . import _geoswim
from ._empirical_system import EmpiricalSystem
from ._gait import Gait
from ._optimal import OptimalCoordinates, _coords_for
from ._results import Efficiency, _array, _floats, _pairs, _report
from ._system import FloatArray, RangeLike, System

__all__ = [
    "BodySimulationResult",
    "SimulationResult",
    "SimulationResultNd",
    "simulate",
    "simulate_body",
]

CONVENTION = "xi = -A alpha_dot"


def _shared_fields(r: Mapping[str, Any], d: Mapping[str, Any], gait: Gait) -> Dict[str, Any]:
    """The attributes :class:`SimulationResult` and :class:`BodySimulationResult` share, from
    the native result ``r`` and its parsed report ``d``."""
    integration = d["integration"]
    return {
        "system": str(d["system"]),
        "gait": gait,
        "displacement": _array(d["displacement"]),
        "bvi": _array(d["bvi"]),
        "cost": float(d["cost"]),
        "efficiency": Efficiency._from_dict(d["efficiency"]),
        "trajectory": r["trajectory"],
        "periods": int(d["periods"]),
        "steps_per_period": int(integration["steps_per_period"]),
        "error_estimate": float(integration["error_estimate"]),
        "converged": bool(integration["converged"]),
        "_json": str(r["report"]),
    }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What :func:`simulate` found (docs/interfaces.md §3; all vectors are (x, y, theta)).

    Every value is read from the native module's serialisation of geoswim-core's
    ``SimulationReport``, the object ``geoswim simulate --json`` prints, which
    :meth:`to_dict` returns; only the trajectories (not in the JSON) are arrays of their own.

    Attributes:
        system: the system's name.
        gait: the gait simulated.
        displacement: (3,) net g(T) from g(0) = identity, ``g_dot = g xi^``,
            ``xi = -A(alpha) alpha_dot``, in the system's base frame.
        displacement_optimal: (3,) the same in minimum-perturbation coordinates.
        bvi: (3,) body-velocity integral ``int xi dt = -oint A dalpha``.
        bvi_optimal: (3,) the same with A_opt.
        cbvi: (3,) corrected BVI ``iint DA_opt dalpha`` over the enclosed region.
        cost: metric path length ``int sqrt(alpha_dot^T M alpha_dot) dt``.
        efficiency: ``displacement_optimal / cost`` per component.
        trajectory: (n, 4) columns (t, x, y, theta) of g(t) in the base frame,
            ``trajectory_samples`` points per period plus t = T.
        trajectory_optimal: (n, 4) the same in optimal coordinates.
        periods: periods simulated (T).
        steps_per_period, error_estimate, converged: the integration (step
            doubling until successive results agree to the tolerance;
            Richardson estimate of the remaining error).
        coords: the optimal coordinates used.
        support: a data-defined system's support in words (:class:`EmpiricalSystem`), else None.
    """

    system: str
    gait: Gait
    displacement: FloatArray
    displacement_optimal: FloatArray
    bvi: FloatArray
    bvi_optimal: FloatArray
    cbvi: FloatArray
    cost: float
    efficiency: Efficiency
    trajectory: FloatArray
    trajectory_optimal: FloatArray
    periods: int
    steps_per_period: int
    error_estimate: float
    converged: bool
    coords: OptimalCoordinates
    support: Optional[str] = None
    _json: str = field(default="", repr=False)

    @classmethod
    def _from_native(cls, r: Mapping[str, Any], gait: Gait, coords: OptimalCoordinates) -> SimulationResult:
        d = _report(r["report"])
        return cls(
            **_shared_fields(r, d, gait),
            displacement_optimal=_array(d["displacement_optimal"]),
            bvi_optimal=_array(d["bvi_optimal"]),
            cbvi=_array(d["cbvi"]),
            trajectory_optimal=r["trajectory_optimal"],
            coords=coords,
            support=None if d.get("support") is None else str(d["support"]),
        )

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``geoswim simulate --json`` (same keys, same numbers): the
        serialisation of the core's ``SimulationReport``, with ``"support"`` for a
        data-defined system."""
        return _report(self._json)


@dataclass(frozen=True, eq=False)
class SimulationResultNd(SimulationResult):
    """What :func:`simulate` found for a system of m != 2 shape variables (docs/interfaces.md
    §9): a :class:`SimulationResult` whose base-frame values are those of
    :func:`simulate_body` and whose optimal-coordinate values come from the m-D coordinates
    (``coords``, beta multilinear on the n^m grid):

    - ``displacement_optimal`` = ``beta(alpha0)^-1 g(T) beta(alpha0)`` and ``trajectory_optimal``
      = ``beta(alpha0)^-1 g(t) beta(alpha(t))``, exact for that beta (no second integration);
    - ``bvi_optimal`` and ``cbvi`` are NaN (not defined here: A_opt jumps across cell faces, and
      in 3 or more dimensions a closed gait bounds no unique surface); ``to_dict()`` gives null;
    - ``efficiency`` is ``displacement / cost`` in the base frame (``efficiency_frame``), as the
      m-D optimiser's objective.

    Attributes (besides :class:`SimulationResult`'s):
        shape_variables: m.
        optimal_note: what is exact and what is approximate (the CLI's ``optimal_note``).
        efficiency_frame: ``"body"``.
        coords_nodes_requested: the nodes per axis asked for (``coords_nodes``; ``coords.nodes``
            when ``coords`` was given); ``coords_capped``: True when the budget of 32,768 nodes
            lowered them to ``coords.nodes`` (the CLI's ``coords.nodes_requested`` and
            ``coords.capped``).
    """

    shape_variables: int = 0
    optimal_note: str = ""
    efficiency_frame: str = "body"
    coords_nodes_requested: int = 0
    coords_capped: bool = False

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``geoswim simulate --json`` for m != 2 (same keys, same numbers)."""
        return {
            "system": self.system,
            "gait": self.gait.to_dict(),
            "convention": CONVENTION,
            "shape_variables": self.shape_variables,
            "displacement": _floats(self.displacement),
            "displacement_optimal": _floats(self.displacement_optimal),
            "bvi": _floats(self.bvi),
            "bvi_optimal": None,
            "cbvi": None,
            "cost": self.cost,
            "efficiency": self.efficiency.to_dict(),
            "efficiency_frame": self.efficiency_frame,
            "optimal": None,
            "optimal_note": self.optimal_note,
            "integration": {
                "steps_per_period": self.steps_per_period,
                "error_estimate": self.error_estimate,
                "converged": self.converged,
            },
            "coords": {
                "nodes": self.coords.nodes,
                "domain": _pairs(self.coords.domain),
                "reference": list(self.coords.reference),
                "nodes_requested": self.coords_nodes_requested,
                "capped": self.coords_capped,
            },
            "periods": self.periods,
        }


def simulate(
    system: Union[System, EmpiricalSystem],
    gait: Gait,
    periods: int = 1,
    tolerance: float = 1e-10,
    coords_nodes: int = 31,
    *,
    coords_range: Optional[RangeLike] = None,
    coords: Optional[OptimalCoordinates] = None,
    trajectory_samples: int = 100,
    min_steps: int = 32,
    max_steps: int = 1 << 16,
) -> SimulationResult:
    """Simulate a gait: ``g_dot = g xi^`` with ``xi = -A(alpha) alpha_dot`` from g(0) = e.

    In body and in minimum-perturbation coordinates: displacement g(T), BVI
    ``int xi dt``, corrected BVI ``iint DA_opt``, cost
    ``int sqrt(alpha_dot^T M alpha_dot) dt`` and ``efficiency =
    displacement_optimal / cost`` (fourth-order Magnus steps at two Gauss
    points, step count doubled from ``min_steps`` until successive results
    agree to ``tolerance`` or ``max_steps`` is reached). The defaults are those
    of ``geoswim simulate``, whose ``--json`` numbers :meth:`SimulationResult.to_dict`
    reproduces bit for bit.

    Args:
        system: the swimmer (two shape variables for the optimal coordinates).
        gait: the shape path.
        periods: number of periods T.
        tolerance: target absolute accuracy of displacement, BVI and cost.
        coords_nodes: finite-element nodes per axis of the optimal coordinates (for m != 2
            capped at ``_geoswim.coords_nodes_nd(coords_nodes, m)``, at most 32,768 nodes,
            as ``geoswim simulate``).
        coords_range: their domain (default ``system.default_range``).
        coords: reuse already solved optimal coordinates (of this system)
            instead of ``coords_nodes``/``coords_range``.
        trajectory_samples: poses recorded per period.

    Runs without the GIL; Ctrl-C raises KeyboardInterrupt at once (the
    computation is abandoned in the background: geoswim-core has no
    cancellation hook).

    Raises:
        ShapeError: the gait's dimension is not the system's.
        ConfigError: invalid gait or settings.
        ValueError: ``coords`` of another system, a bad tolerance, or a data-defined system
            of m != 2 shape variables.
        SingularError, StretchError: along the gait (the message gives t).

    For a system of m != 2 shape variables the result is a :class:`SimulationResultNd`
    (the base frame as :func:`simulate_body`, ``displacement_optimal`` in the m-D optimal
    coordinates; ``bvi_optimal`` and ``cbvi`` NaN).
    """
    if not isinstance(system, (System, EmpiricalSystem)):
        raise TypeError(
            f"system must be a geoswim.System or EmpiricalSystem, got {type(system).__name__}"
        )
    if not isinstance(gait, Gait):
        raise TypeError(f"gait must be a geoswim.Gait, got {type(gait).__name__}")
    if system.n_shapes != 2:
        if isinstance(system, EmpiricalSystem):
            raise ValueError(
                f"a data-defined system of {system.n_shapes} shape variables cannot be simulated"
            )
        return _simulate_nd(
            system, gait, periods, tolerance, coords_nodes, coords_range, coords,
            min_steps, max_steps, trajectory_samples,
        )
    oc = _coords_for(system, coords, coords_nodes, coords_range)
    r = _geoswim.simulate(
        system._inner,
        gait._inner,
        oc._planar("simulate"),
        periods=operator.index(periods),
        tolerance=float(tolerance),
        min_steps=operator.index(min_steps),
        max_steps=operator.index(max_steps),
        trajectory_samples=operator.index(trajectory_samples),
    )
    return SimulationResult._from_native(r, gait, oc)


def _simulate_nd(
    system: System,
    gait: Gait,
    periods: int,
    tolerance: float,
    coords_nodes: int,
    coords_range: Optional[RangeLike],
    coords: Optional[OptimalCoordinates],
    min_steps: int,
    max_steps: int,
    trajectory_samples: int,
) -> "SimulationResultNd":
    """:func:`simulate` for m != 2 shape variables (see :class:`SimulationResultNd`)."""
    m = system.n_shapes
    requested = operator.index(coords_nodes)
    nodes = _geoswim.coords_nodes_nd(requested, m)
    oc = _coords_for(system, coords, nodes, coords_range)
    if coords is not None:
        requested = oc.nodes
    if not isinstance(oc._inner, _geoswim.OptimalCoordinatesNd):
        raise ValueError("coords belong to another system than the one given")
    periods = operator.index(periods)
    d = _geoswim.simulate_nd(
        gait._inner, oc._inner, periods=periods, tolerance=float(tolerance),
        min_steps=operator.index(min_steps), max_steps=operator.index(max_steps),
        trajectory_samples=operator.index(trajectory_samples),
    )
    nan = np.full(3, np.nan)
    return SimulationResultNd(
        system=system.name,
        gait=gait,
        displacement=d["displacement"],
        displacement_optimal=d["displacement_optimal"],
        bvi=d["bvi"],
        bvi_optimal=nan,
        cbvi=nan.copy(),
        cost=float(d["cost"]),
        efficiency=Efficiency._from_array(d["efficiency"]),
        trajectory=d["trajectory"],
        trajectory_optimal=d["trajectory_optimal"],
        periods=periods,
        steps_per_period=int(d["steps_per_period"]),
        error_estimate=float(d["error_estimate"]),
        converged=bool(d["converged"]),
        coords=oc,
        shape_variables=m,
        optimal_note=str(d["optimal_note"]),
        coords_nodes_requested=requested,
        coords_capped=oc.nodes < requested,
    )


@dataclass(frozen=True, eq=False)
class BodySimulationResult:
    """What :func:`simulate_body` found: a gait of a system with any number m of shape
    variables, in the system's base frame only (docs/interfaces.md §9; all vectors are
    (x, y, theta)). Every value is read from the serialisation of geoswim-core's
    ``BodySimulationReport``, which :meth:`to_dict` returns.

    Attributes:
        system: the system's name.
        gait: the gait simulated.
        displacement: (3,) net g(T) from g(0) = identity, ``g_dot = g xi^``,
            ``xi = -A(alpha) alpha_dot``, in the system's base frame.
        bvi: (3,) body-velocity integral ``int xi dt = -oint A dalpha``.
        cost: metric path length ``int sqrt(alpha_dot^T M alpha_dot) dt``.
        efficiency: ``displacement / cost`` per component (base frame).
        trajectory: (n, 4) columns (t, x, y, theta) of g(t) in the base frame.
        periods, steps_per_period, error_estimate, converged: as :class:`SimulationResult`.
        shape_variables: m.
        optimal_note: why no optimal-coordinate values are reported (:func:`simulate` also
            gives them, for any m).
    """

    system: str
    gait: Gait
    displacement: FloatArray
    bvi: FloatArray
    cost: float
    efficiency: Efficiency
    trajectory: FloatArray
    periods: int
    steps_per_period: int
    error_estimate: float
    converged: bool
    shape_variables: int
    optimal_note: str
    _json: str = field(default="", repr=False)

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``geoswim simulate --json`` for m != 2 (same keys, same numbers):
        the serialisation of the core's ``BodySimulationReport``."""
        return _report(self._json)


def simulate_body(
    system: System,
    gait: Gait,
    periods: int = 1,
    tolerance: float = 1e-10,
    *,
    trajectory_samples: int = 100,
    min_steps: int = 32,
    max_steps: int = 1 << 16,
) -> BodySimulationResult:
    """Simulate a gait in the system's base frame only, for any number m of shape variables
    (e.g. a four-link chain, m = 3): displacement g(T), BVI, cost and ``displacement / cost``,
    by the integration of :func:`simulate` (whose base-frame numbers it reproduces for any m).
    Its :meth:`BodySimulationResult.to_dict` is the m != 2 JSON of ``geoswim simulate`` with the
    optimal-coordinate keys null.

    Raises:
        ShapeError: the gait's dimension is not the system's.
        ConfigError: invalid gait or settings.
        ValueError: a bad tolerance.
    """
    if not isinstance(system, System):
        raise TypeError(f"system must be a geoswim.System, got {type(system).__name__}")
    if not isinstance(gait, Gait):
        raise TypeError(f"gait must be a geoswim.Gait, got {type(gait).__name__}")
    r = _geoswim.simulate(
        system._inner,
        gait._inner,
        None,
        periods=operator.index(periods),
        tolerance=float(tolerance),
        min_steps=operator.index(min_steps),
        max_steps=operator.index(max_steps),
        trajectory_samples=operator.index(trajectory_samples),
    )
    d = _report(r["report"])
    return BodySimulationResult(
        **_shared_fields(r, d, gait),
        shape_variables=int(d["shape_variables"]),
        optimal_note=str(d["optimal_note"]),
    )
