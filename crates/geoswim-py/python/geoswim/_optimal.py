"""Minimum-perturbation ("optimal") coordinates: :class:`OptimalCoordinates`.

A shape-dependent change of body frame beta(alpha) in SE(2), ``g_opt = g beta(alpha)``,
chosen to make the connection as small as possible over a rectangular shape
domain (least squares, rotation first, then translation; Q1 finite elements
on an n x n grid, beta = identity at the reference shape). The exact
connection in these coordinates is ``A_opt = Ad_{beta^-1} A - J_beta``
(``J_beta`` column i = ``beta^-1 d beta / d alpha_i``). Computed by
geoswim-core (``optimal.rs``; for m != 2 shape variables ``optimal_nd.rs``: the same two
problems on the n^m grid, beta multilinear between the nodes).
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple, Union

import numpy.typing as npt

from . import _geoswim
from ._empirical_system import EmpiricalSystem
from ._gait import Gait
from ._system import FloatArray, RangeLike, System, _as_ranges, _as_shape

__all__ = ["OptimalCoordinates", "OptimalCoordinatesGrid"]


@dataclass(frozen=True, eq=False)
class OptimalCoordinatesGrid:
    """beta, A_opt and DA_opt on an n x n uniform grid (``indexing='ij'``).

    Attributes:
        alpha1, alpha2: (n, n) shape variables, ``alpha1[i, j] = axis1[i]``, ``alpha2[i, j] = axis2[j]``.
        beta: (n, n, 3) beta(alpha) as (x, y, theta), theta in (-pi, pi].
        A: (n, n, 3, 2) A_opt, rows (x, y, theta), columns shape variables.
        ccf: (n, n, 3) DA_opt.
    """

    alpha1: FloatArray
    alpha2: FloatArray
    beta: FloatArray
    A: FloatArray
    ccf: FloatArray

    def to_dict(self) -> Dict[str, FloatArray]:
        """The arrays by name (the same objects, not copies)."""
        return {"alpha1": self.alpha1, "alpha2": self.alpha2, "beta": self.beta, "A": self.A, "ccf": self.ccf}


class OptimalCoordinates:
    """Minimum-perturbation coordinates of a system (any number m of shape variables).

    ``OptimalCoordinates(system, nodes=31, range=None)`` solves for beta on a
    ``nodes x nodes`` finite-element grid over ``range`` (``(lo, hi)`` for both
    axes or one pair per axis; default ``system.default_range``), exactly as
    ``geoswim simulate/optimize --coords-nodes N --coords-range LO,HI``. The
    solve releases the GIL and honours Ctrl-C. Objects pickle (the solve is
    repeated on unpickling; it is deterministic, so the copy is identical).

    For m != 2 (e.g. a four-link chain) the grid is ``nodes^m`` (docs/physics.md §8.5): beta is
    multilinear between the nodes, :meth:`ccf` gives one twist per pair (i, j), i < j,
    ``DA_opt = Ad_{beta^-1} DA``, and :meth:`corrected_bvi` and :meth:`grid` are 2-D only
    (``system.connection_grid(n, coords=...)`` samples A_opt and DA_opt in m-D). Note that
    :func:`simulate` and ``geoswim simulate`` cap the nodes at
    ``_geoswim.coords_nodes_nd(nodes, m)`` (at most 32,768 nodes); this constructor does not.

    Raises:
        ConfigError: nodes < 3, more than 250,000 nodes, or a bad range.
    """

    __slots__ = ("_inner", "_field")
    _inner: Union[_geoswim.OptimalCoordinates, _geoswim.OptimalCoordinatesNd]
    _field: Optional[EmpiricalSystem]

    def __init__(
        self,
        system: Union[System, EmpiricalSystem],
        nodes: int = 31,
        range: Optional[RangeLike] = None,
    ) -> None:
        if isinstance(system, EmpiricalSystem):
            # a data-defined system: default domain the largest supported rectangle
            inner = system._inner.optimal_coordinates(operator.index(nodes), _as_ranges(range, 2))
            object.__setattr__(self, "_inner", inner)
            object.__setattr__(self, "_field", system)
            return
        if not isinstance(system, System):
            raise TypeError(
                f"system must be a geoswim.System or EmpiricalSystem, got {type(system).__name__}"
            )
        ranges = _as_ranges(range, system.n_shapes)
        if system.n_shapes != 2:
            nd = _geoswim.OptimalCoordinatesNd(system._inner, operator.index(nodes), ranges)
            object.__setattr__(self, "_inner", nd)
        else:
            planar = _geoswim.OptimalCoordinates(system._inner, operator.index(nodes), ranges)
            object.__setattr__(self, "_inner", planar)
        object.__setattr__(self, "_field", None)

    def _planar(self, what: str) -> _geoswim.OptimalCoordinates:
        """The 2-D native coordinates, or ValueError naming ``what`` and the dimension."""
        if isinstance(self._inner, _geoswim.OptimalCoordinates):
            return self._inner
        raise ValueError(
            f"{what} is defined for 2 shape variables; {self.system.name!r} has "
            f"{self.n_shapes}{_ND_HINTS.get(what, '')}"
        )

    @property
    def n_shapes(self) -> int:
        """Number of shape variables m."""
        return len(self._inner.domain)

    # ------------------------------------------------------------------- properties

    @property
    def system(self) -> Union[System, EmpiricalSystem]:
        """The system the coordinates belong to."""
        if self._field is not None:
            return self._field
        return System._from_native(self._inner.system)

    @property
    def nodes(self) -> int:
        """Finite-element nodes per axis."""
        return self._inner.nodes

    @property
    def range(self) -> Tuple[Tuple[float, float], ...]:
        """The ranges as given (one ``(lo, hi)`` per shape variable)."""
        return tuple(self._inner.ranges)

    @property
    def domain(self) -> Tuple[Tuple[float, float], ...]:
        """The finite-element domain, one ``(lo, hi)`` per axis (``hi = lo + h (n - 1)``)."""
        return tuple(self._inner.domain)

    @property
    def reference(self) -> Tuple[float, ...]:
        """The shape where beta is the identity (0 when inside the domain, else its centre)."""
        return tuple(self._inner.reference)

    # ------------------------------------------------------------------ evaluation

    def nodal_beta(self) -> FloatArray:
        """beta at the finite-element nodes, shape (n, n, 3): ``[i, j]`` at
        ``(axis1[i], axis2[j])``, last axis (x, y, theta) (theta not wrapped); for m != 2,
        shape (n, ..., n, 3) (m axes)."""
        return self._inner.nodal_beta()

    def beta(self, alpha: npt.ArrayLike) -> FloatArray:
        """beta(alpha) as (x, y, theta), shape (3,), theta in (-pi, pi].

        Between the nodes beta is the natural bicubic spline through the nodal values
        (for m != 2: multilinear).

        Raises:
            ShapeError: alpha is not 2 finite numbers, or lies outside the domain.
        """
        pose, _ = self._inner.beta(_as_shape(alpha))
        return pose

    def beta_jacobian(self, alpha: npt.ArrayLike) -> FloatArray:
        """J_beta(alpha), shape (3, m): column i = ``beta^-1 d beta / d alpha_i`` (body velocity)."""
        _, jac = self._inner.beta(_as_shape(alpha))
        return jac

    def connection(self, alpha: npt.ArrayLike) -> FloatArray:
        """The local connection in optimal coordinates, shape (3, m):
        ``A_opt = Ad_{beta^-1} A - J_beta`` (so ``xi_opt = -A_opt alpha_dot``)."""
        return self._inner.connection(_as_shape(alpha))

    def ccf(self, alpha: npt.ArrayLike) -> FloatArray:
        """The constraint curvature in optimal coordinates, shape (3,):
        ``DA_opt = -(dA_opt,2/da1 - dA_opt,1/da2) + [A_opt,1, A_opt,2]``; for m != 2, shape
        (pairs, 3), one row per pair (i, j), i < j, lexicographic: ``Ad_{beta^-1} DA_ij`` (exact
        inside every cell of the multilinear beta, and continuous across cell faces)."""
        return self._inner.ccf(_as_shape(alpha))

    def corrected_bvi(self, gait: Gait) -> FloatArray:
        """The corrected BVI ``cBVI = iint w(alpha) DA_opt dalpha`` over the region the
        gait encloses (w its winding number), shape (3,)."""
        return self._planar("corrected_bvi").corrected_bvi(gait._inner)

    def grid(self, n: int, *, range: Optional[RangeLike] = None) -> OptimalCoordinatesGrid:
        """beta, A_opt and DA_opt on an n x n grid over ``range`` (default: the domain).

        Each point is computed independently (in parallel, without the GIL), so
        every value equals the point evaluation at ``(alpha1[i, j], alpha2[i, j])``
        bit for bit.
        """
        d = self._planar("grid").grid(operator.index(n), _as_ranges(range, 2))
        return OptimalCoordinatesGrid(
            alpha1=d["alpha1"], alpha2=d["alpha2"], beta=d["beta"], A=d["A"], ccf=d["ccf"]
        )

    # ------------------------------------------------------------ serialisation etc.

    def __reduce__(
        self,
    ) -> Tuple[
        Callable[..., OptimalCoordinates],
        Tuple[Union[System, EmpiricalSystem], int, Tuple[Tuple[float, float], ...]],
    ]:
        return (OptimalCoordinates, (self.system, self.nodes, self.range))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"geoswim.OptimalCoordinates is immutable (cannot set {name!r})")

    def __repr__(self) -> str:
        nodes = "x".join([str(self.nodes)] * self.n_shapes)
        return f"<geoswim.OptimalCoordinates {self.system.name!r} ({nodes} nodes over {self.range})>"


_ND_HINTS = {
    "grid": " (System.connection_grid(n, coords=...) samples A_opt and DA_opt in m-D)",
    "corrected_bvi": " (in 3 or more dimensions a closed gait bounds no unique surface)",
}


def _coords_for(
    system: Union[System, EmpiricalSystem],
    coords: Optional[OptimalCoordinates],
    coords_nodes: int,
    coords_range: Optional[RangeLike],
) -> OptimalCoordinates:
    """The given coordinates (checked to belong to ``system``) or new ones."""
    if coords is None:
        return OptimalCoordinates(system, coords_nodes, coords_range)
    if not isinstance(coords, OptimalCoordinates):
        raise TypeError(f"coords must be a geoswim.OptimalCoordinates, got {type(coords).__name__}")
    if isinstance(system, EmpiricalSystem) or coords._field is not None:
        if coords._field is not system:
            raise ValueError("coords belong to another system than the one given")
        return coords
    if coords.system != system:
        raise ValueError("coords belong to another system than the one given")
    return coords

