"""``geoswim.optimize``: the gait of maximum efficiency (or displacement) along x, y or theta."""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional, Tuple, Union

from . import _geoswim
from ._empirical_system import EmpiricalSystem
from ._gait import Gait
from ._optimal import OptimalCoordinates, _coords_for
from ._results import Efficiency, _array, _report
from ._system import FloatArray, RangeLike, System, _as_ranges

__all__ = ["OBJECTIVES", "DIRECTIONS", "BodyOptimalGaitResult", "OptimalGaitResult", "optimize", "optimize_body"]

OBJECTIVES = ("efficiency", "displacement")
"""Objectives :func:`optimize` knows."""
DIRECTIONS = ("x", "y", "theta")
"""Components of the displacement :func:`optimize` can target."""


def _shared_fields(r: Mapping[str, Any], d: Mapping[str, Any]) -> Dict[str, Any]:
    """The attributes :class:`OptimalGaitResult` and :class:`BodyOptimalGaitResult` share, from
    the native result ``r`` and its parsed report ``d``."""
    convergence = d["convergence"]
    return {
        "system": str(d["system"]),
        "objective": str(d["objective"]),
        "direction": str(d["direction"]),
        "gait": Gait._from_native(r["gait"]),
        "cost": float(d["cost"]),
        "efficiency": Efficiency._from_dict(d["efficiency"]),
        "status": str(convergence["status"]),
        "iterations": int(convergence["iterations"]),
        "evaluations": int(convergence["evaluations"]),
        "gradient_norm": float(convergence["gradient_norm"]),
        "history": _array(convergence["objective_history"]),
        "sense": float(r["sense"]),
        "cost_budget": None if d["cost_budget"] is None else float(d["cost_budget"]),
    }


class _OptimumMixin:
    """What :class:`OptimalGaitResult` and :class:`BodyOptimalGaitResult` compute alike from
    their attributes (each names the array its objective reads in ``_displacement_key``)."""

    _displacement_key = "displacement_optimal"
    status: str
    objective: str
    direction: str
    efficiency: Efficiency
    _json: str

    @property
    def converged(self) -> bool:
        """Whether the optimiser reached a first-order optimum."""
        return self.status == "converged"

    @property
    def objective_value(self) -> float:
        """The exact objective: ``efficiency[direction]``, or the direction's component of the
        displacement (``displacement_optimal``, or ``displacement`` in the base frame for
        m != 2)."""
        if self.objective == "efficiency":
            return self.efficiency[self.direction]
        displacement: FloatArray = getattr(self, self._displacement_key)
        return float(displacement[DIRECTIONS.index(self.direction)])

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``geoswim optimize --json`` (same keys, same numbers): the
        serialisation of the core's ``OptimizationReport`` (``BodyOptimizationReport`` for
        m != 2), with ``"support"`` for a data-defined system."""
        return _report(self._json)


@dataclass(frozen=True, eq=False)
class OptimalGaitResult(_OptimumMixin):
    """What :func:`optimize` found (docs/interfaces.md §4).

    Every value but ``gait``, ``sense``, ``trajectory_optimal`` and ``coords`` is read from the
    native module's serialisation of geoswim-core's ``OptimizationReport``, the object
    ``geoswim optimize --json`` prints, which :meth:`to_dict` returns.

    Attributes:
        system: the system's name.
        objective: ``efficiency`` (J = D_dir / C) or ``displacement`` (J = D_dir, C <= budget,
            or no budget when ``unconstrained``).
        direction: ``x``, ``y`` or ``theta``.
        gait: the optimal gait, a Fourier series of the optimiser's order.
        displacement_optimal: (3,) exact net displacement in optimal coordinates (simulated).
        cost: exact metric cost ``int sqrt(alpha_dot^T M alpha_dot) dt``.
        efficiency: ``displacement_optimal / cost`` per component.
        status: ``converged``, ``stalled`` or ``iteration-limit`` (never an error).
        iterations: trust-region steps taken; evaluations: surrogate evaluations.
        gradient_norm: final projected gradient norm chi.
        history: (k,) surrogate J of the seed and after every accepted step.
        sense: +1 or -1, the optimiser maximised sense * J (the seed's sense of motion).
        cost_budget: the metric length allowed (``displacement`` with a budget), else None.
        unconstrained: whether this is the maximum-displacement gait without a cost
            constraint (simple closed curves; it follows the CCF's zero contour).
        surrogate_cbvi: (3,) the surrogate's corrected BVI ``iint DA_opt``;
        surrogate_cost, surrogate_objective: the surrogate's C and J.
        trajectory_optimal: (n, 4) (t, x, y, theta) of the final simulation.
        coords: the optimal coordinates used.
        support: a data-defined system's support in words (:class:`EmpiricalSystem`), else None.
    """

    system: str
    objective: str
    direction: str
    gait: Gait
    displacement_optimal: FloatArray
    cost: float
    efficiency: Efficiency
    status: str
    iterations: int
    evaluations: int
    gradient_norm: float
    history: FloatArray
    sense: float
    cost_budget: Optional[float]
    unconstrained: bool
    surrogate_cbvi: FloatArray
    surrogate_cost: float
    surrogate_objective: float
    trajectory_optimal: FloatArray
    coords: OptimalCoordinates
    support: Optional[str] = None
    _json: str = field(default="", repr=False)

    @classmethod
    def _from_native(cls, r: Mapping[str, Any], coords: OptimalCoordinates) -> OptimalGaitResult:
        d = _report(r["report"])
        surrogate = d["surrogate"]
        return cls(
            **_shared_fields(r, d),
            displacement_optimal=_array(d["displacement_optimal"]),
            unconstrained=bool(d["unconstrained"]),
            surrogate_cbvi=_array(surrogate["cbvi"]),
            surrogate_cost=float(surrogate["cost"]),
            surrogate_objective=float(surrogate["objective"]),
            trajectory_optimal=r["trajectory_optimal"],
            coords=coords,
            support=None if d.get("support") is None else str(d["support"]),
            _json=str(r["report"]),
        )


@dataclass(frozen=True, eq=False)
class BodyOptimalGaitResult(_OptimumMixin):
    """What :func:`optimize` found for a system of m != 2 shape variables (docs/interfaces.md §9):
    the gait maximising the exact net displacement of one period in the system's base frame
    (``efficiency``: per unit metric cost; ``displacement``: at the seed's cost or
    ``cost_budget``), quasi-Newton steps on a fixed-step objective with difference gradients.
    Every value but ``gait``, ``sense`` and ``trajectory`` is read from the serialisation of
    geoswim-core's ``BodyOptimizationReport``, which :meth:`to_dict` returns.

    Attributes:
        system, objective, direction, gait, cost, efficiency, status, iterations,
        evaluations, gradient_norm, history, sense, cost_budget: as :class:`OptimalGaitResult`,
            but in the base frame.
        displacement: (3,) exact net displacement in the base frame (simulated).
        relative_gradient: ``|grad J| * W / |J|``, the quantity of the convergence test.
        bound_active: whether the amplitude bound holds with equality at the end.
        steps, objective_fixed_steps: the optimiser's fixed Magnus steps and its J there.
        trajectory: (n, 4) (t, x, y, theta) of the final simulation.
        domain: the box the gait was kept in, one (lo, hi) per shape variable.
        shape_variables: m.
        optimal_note: why no optimal-coordinate values are reported.
    """

    system: str
    objective: str
    direction: str
    gait: Gait
    displacement: FloatArray
    cost: float
    efficiency: Efficiency
    status: str
    iterations: int
    evaluations: int
    gradient_norm: float
    relative_gradient: float
    bound_active: bool
    history: FloatArray
    sense: float
    cost_budget: Optional[float]
    steps: int
    objective_fixed_steps: float
    trajectory: FloatArray
    domain: Tuple[Tuple[float, float], ...]
    shape_variables: int
    optimal_note: str
    frame: str = "body"
    _json: str = field(default="", repr=False)
    _displacement_key = "displacement"


def optimize_body(
    system: System,
    objective: str = "efficiency",
    direction: str = "x",
    *,
    seed: Optional[Gait] = None,
    order: int = 4,
    max_iterations: int = 200,
    coords_range: Optional[RangeLike] = None,
    gradient_tolerance: Optional[float] = None,
    initial_radius: Optional[float] = None,
    panels: Optional[int] = None,
    amplitude_fraction: Optional[float] = None,
    cost_budget: Optional[float] = None,
    simulation_tolerance: Optional[float] = None,
) -> BodyOptimalGaitResult:
    """Optimise a gait of a system with any number m >= 2 of shape variables in its base
    frame: the exact net displacement of one period per unit cost (``efficiency``), or at the
    seed's cost or ``cost_budget`` (``displacement``), over Fourier gaits of order ``order``
    inside the box ``coords_range`` (one (lo, hi) for every shape variable, or one per
    variable; default the system's window). Quasi-Newton steps on a fixed-step objective with
    difference gradients (docs/physics.md §8.2). For m != 2 its
    :meth:`BodyOptimalGaitResult.to_dict` is the JSON of ``geoswim optimize``.

    Raises:
        ConfigError: m = 1, unknown objective or direction, an invalid setting, or a seed
            outside the box.
    """
    if not isinstance(system, System):
        raise TypeError(f"system must be a geoswim.System, got {type(system).__name__}")
    if seed is not None and not isinstance(seed, Gait):
        raise TypeError(f"seed must be a geoswim.Gait or None, got {type(seed).__name__}")
    m = system.n_shapes
    given = _as_ranges(coords_range, m)
    box = [(float(a), float(b)) for a, b in system.default_range] if given is None else given
    r = _geoswim.optimize_body(
        system._inner,
        str(objective),
        str(direction),
        seed=None if seed is None else seed._inner,
        range=box,
        order=operator.index(order),
        max_iterations=operator.index(max_iterations),
        gradient_tolerance=gradient_tolerance,
        initial_radius=initial_radius,
        panels=None if panels is None else operator.index(panels),
        amplitude_fraction=amplitude_fraction,
        cost_budget=cost_budget,
        simulation_tolerance=simulation_tolerance,
    )
    d = _report(r["report"])
    convergence, fixed = d["convergence"], d["fixed_steps"]
    return BodyOptimalGaitResult(
        **_shared_fields(r, d),
        displacement=_array(d["displacement"]),
        relative_gradient=float(convergence["relative_gradient"]),
        bound_active=bool(convergence["bound_active"]),
        steps=int(fixed["steps"]),
        objective_fixed_steps=float(fixed["objective"]),
        trajectory=r["trajectory"],
        domain=tuple((float(lo), float(hi)) for lo, hi in d["domain"]),
        shape_variables=int(d["shape_variables"]),
        optimal_note=str(d["optimal_note"]),
        frame=str(d["frame"]),
        _json=str(r["report"]),
    )


def optimize(
    system: Union[System, EmpiricalSystem],
    objective: str = "efficiency",
    direction: str = "x",
    *,
    seed: Optional[Gait] = None,
    order: int = 4,
    max_iterations: int = 200,
    coords_nodes: int = 31,
    coords_range: Optional[RangeLike] = None,
    coords: Optional[OptimalCoordinates] = None,
    gradient_tolerance: Optional[float] = None,
    initial_radius: Optional[float] = None,
    min_radius: Optional[float] = None,
    panels: Optional[int] = None,
    amplitude_fraction: Optional[float] = None,
    hessian: Optional[str] = None,
    cost_budget: Optional[float] = None,
    unconstrained: bool = False,
    simulation_tolerance: Optional[float] = None,
) -> OptimalGaitResult:
    """Optimise a gait over its Fourier coefficients, in optimal coordinates.

    Two shape variables; for any other number (e.g. a four-link chain) use
    :func:`optimize_body`, which works in the system's base frame.

    Maximises ``J = D_dir / C`` (``efficiency``) or ``J = D_dir`` subject to
    ``C <= cost_budget`` (``displacement``; default budget: the seed's cost;
    ``unconstrained=True``: no budget, the maximum-displacement gait over simple
    closed curves, which follows the zero contour of ``DA_opt`` — thesis fig. 2.4),
    where on the soap-bubble surrogate ``D = iint DA_opt dalpha`` (the corrected
    BVI) and ``C = int sqrt(alpha_dot^T M alpha_dot) dt``; analytic gradients
    (soap-bubble variation ``dD = oint DA_opt (a2' da1 - a1' da2) dt``),
    trust-region QP steps solved by clarabel, the amplitude kept inside the
    domain. The final gait is simulated exactly in optimal coordinates.

    The defaults are those of ``geoswim optimize`` (settings left None keep
    the core's defaults), whose ``--json`` numbers
    :meth:`OptimalGaitResult.to_dict` reproduces bit for bit.

    Args:
        system: the swimmer (two shape variables).
        objective: ``"efficiency"`` or ``"displacement"``.
        direction: ``"x"``, ``"y"`` or ``"theta"``.
        seed: the starting gait (default: a counter-clockwise circle of a
            quarter of the domain's half-width about the reference shape); the
            optimiser keeps its sense of motion.
        order: Fourier harmonics K per shape variable.
        max_iterations: trust-region steps at most.
        coords_nodes, coords_range, coords: the optimal coordinates (as :func:`simulate`).
        hessian: ``"differences"`` (default) or ``"bfgs"``.
        cost_budget: ``displacement``: the metric length allowed (default: the seed's).
        unconstrained: ``displacement`` without a cost budget (excludes ``cost_budget``).

    Runs without the GIL; Ctrl-C raises KeyboardInterrupt (the abandoned
    optimisation finishes in the background).

    Raises:
        ConfigError: unknown objective or direction, or an invalid setting.
        ValueError: unknown hessian model, ``coords`` of another system, or
            ``cost_budget`` together with ``unconstrained=True``.
    """
    if not isinstance(system, (System, EmpiricalSystem)):
        raise TypeError(
            f"system must be a geoswim.System or EmpiricalSystem, got {type(system).__name__}"
        )
    if seed is not None and not isinstance(seed, Gait):
        raise TypeError(f"seed must be a geoswim.Gait or None, got {type(seed).__name__}")
    if system.n_shapes != 2:
        raise ValueError(
            f"optimal coordinates are implemented for 2 shape variables; '{system.name}' has "
            f"{system.n_shapes}: geoswim.optimize_body optimises it in its base frame"
        )
    oc = _coords_for(system, coords, coords_nodes, coords_range)
    r = _geoswim.optimize(
        oc._planar("optimize"),
        str(objective),
        str(direction),
        seed=None if seed is None else seed._inner,
        order=operator.index(order),
        max_iterations=operator.index(max_iterations),
        gradient_tolerance=gradient_tolerance,
        initial_radius=initial_radius,
        min_radius=min_radius,
        panels=None if panels is None else operator.index(panels),
        amplitude_fraction=amplitude_fraction,
        hessian=hessian,
        cost_budget=cost_budget,
        unconstrained=bool(unconstrained),
        simulation_tolerance=simulation_tolerance,
        support=system.support if isinstance(system, EmpiricalSystem) else None,
    )
    return OptimalGaitResult._from_native(r, oc)
