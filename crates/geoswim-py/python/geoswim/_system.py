"""The public :class:`System` and :class:`ConnectionGrid`.

They wrap the native ``geoswim._geoswim.System`` (held as ``self._inner``):
this layer converts inputs to float64 arrays, checks their dimensions and
documents the equations; the numbers come from the Rust crate geoswim-core.

Conventions (docs/physics.md §1): the body velocity is ``xi = (x, y, theta) = -A(alpha) alpha_dot``;
rows of ``A`` are (x, y, theta), columns are shape variables.

Copy semantics: inputs are copied; every returned array is a new, owned,
writable float64 array (never a view of Rust memory or of the input).
"""

from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _geoswim
from ._geoswim import ConfigError, ShapeError

if TYPE_CHECKING:
    from ._empirical_system import EmpiricalSystem

#: The keyword overrides of every constructor (the CLI's --elongation, --drag-ratio, ... flags);
#: the native side parses them into one Rust type, ``geoswim_core::SystemOverrides``.
_OVERRIDES = ("elongation", "drag_ratio", "drag_coefficient", "base_frame", "length", "head_drag")

__all__ = ["ConnectionGrid", "ConnectionGridNd", "System"]

FloatArray = npt.NDArray[np.float64]
"""A float64 numpy array."""

StrPath = Union[str, "os.PathLike[str]"]
RangeLike = Union[Tuple[float, float], Sequence[Tuple[float, float]], npt.ArrayLike]


def _as_shape(alpha: npt.ArrayLike) -> FloatArray:
    """``alpha`` as a 1-D float64 array; ShapeError if it cannot be one."""
    try:
        a = np.asarray(alpha, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ShapeError(f"a shape must be a sequence of real numbers ({err})") from err
    if a.ndim != 1:
        raise ShapeError(
            f"a shape must be one-dimensional (one coordinate per shape variable), "
            f"got an array of shape {a.shape}"
        )
    return a


def _as_ranges(rng: Optional[RangeLike], m: int) -> Optional[List[Tuple[float, float]]]:
    """``(lo, hi)`` for every axis, or one ``(lo, hi)`` per axis, as a list of m pairs."""
    if rng is None:
        return None
    r = np.asarray(rng, dtype=np.float64)
    if r.shape == (2,):
        return [(float(r[0]), float(r[1]))] * m
    if r.ndim == 2 and r.shape[1] == 2:
        return [(float(lo), float(hi)) for lo, hi in r]
    raise ValueError(
        f"range must be (lo, hi) or one (lo, hi) per shape variable, got an array of shape {r.shape}"
    )


@dataclass(frozen=True, eq=False)
class ConnectionGrid:
    """A, M and the CCF sampled on an n x n uniform shape grid (``indexing='ij'``).

    Attributes:
        alpha1: (n, n) first shape variable, ``alpha1[i, j] = axis1[i]``.
        alpha2: (n, n) second shape variable, ``alpha2[i, j] = axis2[j]``.
        A: (n, n, 3, m) local connection, ``xi = -A alpha_dot``, rows (x, y, theta).
        metric: (n, n, m, m) power metric.
        ccf: (n, n, 3) constraint curvature DA = -(dA2/da1 - dA1/da2) + [A1, A2].
    """

    alpha1: FloatArray
    alpha2: FloatArray
    A: FloatArray
    metric: FloatArray
    ccf: FloatArray

    _npz_keys: ClassVar[Tuple[str, ...]] = ("alpha1", "alpha2", "A", "metric", "ccf")

    @property
    def n(self) -> int:
        """Points per axis."""
        return int(self.A.shape[0])

    def to_dict(self) -> Dict[str, FloatArray]:
        """The arrays of ``connection.npz`` by name (the same objects, not copies)."""
        return {key: getattr(self, key) for key in self._npz_keys}


@dataclass(frozen=True, eq=False)
class ConnectionGridNd(ConnectionGrid):
    """A, M and every pair's CCF on the N^m grid of a system with m != 2 shape variables, or on
    a 2-D slice of it (:meth:`System.connection_grid`); the arrays of ``geoswim connection
    --grid N [--slice I,J --at-fixed ...] --out DIR`` (``connection.npz``), bit for bit.

    Attributes:
        alpha: (P, m) the points, C order (the first shape variable varies slowest).
        A: (N, ..., N, 3, m) (m axes; a slice: (N, N, 3, m)) local connection.
        metric: (N, ..., N, m, m) power metric.
        ccf: (N, ..., N, pairs, 3) the CCF of every pair (i, j), i < j, lexicographic.
        ccf_pairs: (pairs, 2) the pairs, 1-based (as the CLI's ``ccf_pairs``).
        alpha1, alpha2: the first and second shape variable at each point, shape of the grid.
        fixed: (m,) the held values of a slice (the slice's own axes hold their middle node);
            for the full grid the middle node of every axis.
        slice: the slice's pair (i, j), 0-based, or None for the full grid.
        coords: ``"body"`` or ``"optimal"``.
    """

    alpha: FloatArray
    ccf_pairs: FloatArray
    fixed: FloatArray
    slice: Optional[Tuple[int, int]]
    coords: str

    _npz_keys: ClassVar[Tuple[str, ...]] = ("alpha", "A", "metric", "ccf", "ccf_pairs")


class System:
    """A drag-dominated swimmer: backbone, elongation, resistive-force drag, base frame.

    Create one with :meth:`System.preset`, :meth:`System.from_toml` or
    :meth:`System.from_toml_string`. Systems are immutable, compare equal when
    their definitions are equal, and pickle (through :meth:`to_toml`).

    Conventions: ``xi = -A(alpha) alpha_dot`` with xi = (x, y, theta) the body
    velocity in the base frame; shapes are 1-D array-likes of m floats.
    """

    __slots__ = ("_inner",)
    _inner: _geoswim.System

    def __init__(self) -> None:
        raise TypeError(
            "create a System with System.preset(...), System.from_toml(...) "
            "or System.from_toml_string(...)"
        )

    @classmethod
    def _from_native(cls, inner: _geoswim.System) -> System:
        self = object.__new__(cls)
        object.__setattr__(self, "_inner", inner)
        return self

    # ----------------------------------------------------------------- constructors

    @classmethod
    def _build(cls, source: str, value: str, args: Dict[str, Any]) -> System:
        """The native constructor: ``source`` is ``preset``, ``file`` or ``text``; the keyword
        overrides are taken from the caller's ``args`` (one dict, one Rust type)."""
        overrides = {k: args[k] for k in _OVERRIDES}
        return cls._from_native(_geoswim.System.build(source, value, overrides))

    @classmethod
    def preset(
        cls,
        name: str,
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
        head_drag: Optional[float] = None,
    ) -> System:
        """A preset swimmer, optionally with changed parameters.

        Args:
            name: ``"purcell"`` (three equal links), ``"serpenoid"``
                (kappa = a1 cos 2 pi u + a2 sin 2 pi u) or ``"piecewise"``
                (two constant-curvature halves); see ``geoswim.PRESETS``.
            elongation: ``"none"``, ``"quadratic:B"`` (lambda = 1 + B kappa^2) or
                ``"absolute:B"`` (lambda = 1 + B |kappa|).
            drag_ratio: lateral : longitudinal drag ratio r (>= 0, default 2).
            drag_coefficient: longitudinal drag coefficient c (> 0, default 1).
            base_frame: ``"center"``, ``"com-mean"``, ``"tail"`` or ``"head"``.
            length: body length L (> 0, default 1).
            head_drag: coefficient c_head >= 0 of an isotropic point drag
                ``F = -c_head v`` at the head tip, added to the Pfaffian
                (docs/physics.md section 6; default 0).

        Raises:
            ConfigError: unknown preset or a parameter outside its domain.
        """
        return cls._build("preset", name, locals())

    @classmethod
    def from_toml(
        cls,
        path: StrPath,
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
        head_drag: Optional[float] = None,
    ) -> System:
        """A system file (TOML, ``version = 1``, unknown keys refused), with the
        same keyword overrides as :meth:`preset`.

        Raises:
            FileNotFoundError, PermissionError, OSError: the file cannot be read.
            ConfigError: the file does not parse or a parameter is invalid.
        """
        return cls._build("file", os.fspath(path), locals())

    @classmethod
    def from_toml_string(
        cls,
        text: str,
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
        head_drag: Optional[float] = None,
    ) -> System:
        """As :meth:`from_toml`, from the text of a system file (errors name it ``<string>``)."""
        return cls._build("text", text, locals())

    @staticmethod
    def from_empirical(
        path: StrPath, metric: Optional[Union[str, System]] = None
    ) -> "EmpiricalSystem":
        """The empirical connection of ``geoswim empirical --out DIR`` (``DIR/empirical.npz``)
        as a data-defined system (docs/empirical.md): the smooth fit inside its support.

        Args:
            path: the ``empirical.npz`` archive.
            metric: the system (or preset name) whose power metric prices the gaits; default
                the identity (cost = shape-space path length).

        Returns:
            An :class:`EmpiricalSystem`, accepted by :class:`OptimalCoordinates`,
            :func:`simulate` and :func:`optimize` like a System.

        Raises:
            FileNotFoundError: no such file.
            ConfigError: not an archive of ``geoswim empirical``, or an unknown metric preset.
        """
        from ._empirical_system import EmpiricalSystem

        m = System.preset(metric) if isinstance(metric, str) else metric
        return EmpiricalSystem.from_npz(path, m)

    # ------------------------------------------------------------------- properties

    @property
    def name(self) -> str:
        """The name used in outputs (the file's ``name`` or the curvature type)."""
        return self._inner.name

    @property
    def n_shapes(self) -> int:
        """Number of shape variables m."""
        return self._inner.n_shapes

    @property
    def default_range(self) -> Tuple[Tuple[float, float], ...]:
        """The default shape window: one ``(lo, hi)`` per shape variable."""
        return tuple(self._inner.default_range)

    # ------------------------------------------------------------------ evaluation

    def connection(self, alpha: npt.ArrayLike) -> FloatArray:
        """The local connection A(alpha), shape (3, m).

        The body velocity is ``xi = -A(alpha) @ alpha_dot`` with
        ``A = omega_xi^-1 omega_alpha`` from the Pfaffian of zero net drag force
        and torque; rows (x, y, theta), in the system's base frame.

        Raises:
            ShapeError: ``alpha`` is not m finite numbers.
            SingularError: the drag block omega_xi is singular (e.g. ``drag_ratio=0``).
            StretchError: the elongation law gave lambda <= 0.
        """
        return self._inner.connection(_as_shape(alpha))

    def metric(self, alpha: npt.ArrayLike) -> FloatArray:
        """The power metric M(alpha), shape (m, m), symmetric positive definite.

        M is the Schur complement ``M = M_aa - omega_a^T omega_xi^-1 omega_a`` of the
        dissipation matrix ``[[omega_xi, omega_a], [omega_a^T, M_aa]]``; the
        power dissipated by a shape change is ``alpha_dot @ M @ alpha_dot``.

        Raises: as :meth:`connection`.
        """
        return self._inner.metric(_as_shape(alpha))

    def ccf(self, alpha: npt.ArrayLike) -> FloatArray:
        """The constraint curvature function at alpha.

        For each pair i < j: ``DA_ij = -(dA_j/da_i - dA_i/da_j) + [A_i, A_j]``
        (A_i the i-th column of A, [., .] the se(2) bracket
        ``[a, b] = (a_y b_t - b_y a_t, b_x a_t - a_x b_t, 0)``); a small
        counter-clockwise loop of area S around alpha moves the body by
        about ``S * DA``. Derivatives are fourth-order differences of the exact A.

        Returns:
            shape (3,) for m = 2 (rows x, y, theta); for any other m, shape
            (pairs, 3) with one row per pair (i, j), i < j, in lexicographic
            order ((0, 3) for m = 1).

        Raises: as :meth:`connection`.
        """
        return self._inner.ccf(_as_shape(alpha))

    def total_length(self, alpha: npt.ArrayLike) -> float:
        """Total physical length ``L * integral_0^1 lambda(kappa(alpha, u)) du``."""
        return self._inner.total_length(_as_shape(alpha))

    def connection_grid(
        self,
        n: int,
        *,
        range: Optional[RangeLike] = None,
        progress: Optional[Callable[[int, int], object]] = None,
        slice: Optional[Tuple[int, int]] = None,
        at_fixed: Optional[Dict[int, float]] = None,
        coords: Optional[Any] = None,
    ) -> ConnectionGrid:
        """A, M and the CCF on an n x n uniform grid; for m != 2 on the n^m grid or a slice.

        For m != 2 the result is a :class:`ConnectionGridNd` (the arrays of ``geoswim
        connection --grid n``): ``slice=(i, j)`` (0-based, i < j; m >= 3) keeps only the plane
        over shape variables i and j, the others held at ``at_fixed`` (``{k: value}``, 0-based;
        default the full grid's middle node), as ``--slice I,J --at-fixed aK=V`` (1-based);
        ``coords`` (a :class:`geoswim.OptimalCoordinates` of this system) gives A_opt and
        DA_opt = Ad_{beta^-1} DA instead (``--coords optimal``). ``progress`` is called once, at
        the end. At most 4,000,000 points.

        Args:
            n: points per axis (>= 2), ``lo + (hi - lo) * i / (n - 1)``.
            range: ``(lo, hi)`` for both axes, or ``[(lo1, hi1), (lo2, hi2)]``;
                default :attr:`default_range`.
            progress: called as ``progress(points_done, points_total)`` on the
                calling thread at most every 50 ms while the grid runs, and once
                with ``(total, total)`` at the end; an exception it raises stops
                the grid and ends the call.

        Every point is computed independently (in parallel, without the GIL), so
        each value equals the point evaluation at ``(alpha1[i, j], alpha2[i, j])``
        bit for bit. Ctrl-C stops the computation itself within one point (the
        core's observer), then raises ``KeyboardInterrupt``.

        Raises:
            ConfigError: n < 2 (also a negative n).
            ValueError: a bad range, slice or ``at_fixed``; ``slice``/``coords`` for m = 2.
            GeoswimError subclasses: as :meth:`connection`, for the first failing point.
        """
        n = operator.index(n)
        if n < 2:
            raise ConfigError(f"connection_grid needs n >= 2 points per axis, got {n}")
        if self.n_shapes != 2:
            return self._connection_grid_nd(n, range, progress, slice, at_fixed, coords)
        if slice is not None or at_fixed is not None or coords is not None:
            raise ValueError(
                "slice, at_fixed and coords apply to m != 2 shape variables "
                "(OptimalCoordinates.grid samples the optimal coordinates of 2)"
            )
        d = self._inner.connection_grid(n, _as_ranges(range, self.n_shapes), progress)
        return ConnectionGrid(
            alpha1=d["alpha1"], alpha2=d["alpha2"], A=d["A"], metric=d["metric"], ccf=d["ccf"]
        )

    def _connection_grid_nd(
        self,
        n: int,
        range: Optional[RangeLike],
        progress: Optional[Callable[[int, int], object]],
        slice: Optional[Tuple[int, int]],
        at_fixed: Optional[Dict[int, float]],
        coords: Optional[Any],
    ) -> ConnectionGridNd:
        """:meth:`connection_grid` for m != 2."""
        m = self.n_shapes
        ranges = _as_ranges(range, m) or list(self.default_range)
        native_coords = None
        if coords is not None:
            inner = getattr(coords, "_inner", None)
            if not isinstance(inner, _geoswim.OptimalCoordinatesNd) or coords.system != self:
                raise ValueError("coords must be the geoswim.OptimalCoordinates of this system")
            native_coords = inner
        pair = None if slice is None else (operator.index(slice[0]), operator.index(slice[1]))
        if at_fixed is not None and pair is None:
            raise ValueError("at_fixed needs a slice")
        fixed = None
        if at_fixed is not None:
            fixed = [(operator.index(k), float(v)) for k, v in at_fixed.items()]
        d = _geoswim.connection_grid_nd(self._inner, n, ranges, pair, fixed, native_coords)
        shape = d["A"].shape[:-2]
        alpha = d["alpha"]
        second = alpha[:, 1] if m > 1 else alpha[:, 0]
        if progress is not None:
            progress(int(alpha.shape[0]), int(alpha.shape[0]))
        return ConnectionGridNd(
            alpha1=alpha[:, 0].reshape(shape).copy(),
            alpha2=second.reshape(shape).copy(),
            A=d["A"],
            metric=d["metric"],
            ccf=d["ccf"],
            alpha=alpha,
            ccf_pairs=d["ccf_pairs"],
            fixed=d["fixed"],
            slice=pair,
            coords="body" if native_coords is None else "optimal",
        )

    # ------------------------------------------------------------ serialisation etc.

    def to_toml(self) -> str:
        """The system as a system file (TOML, ``version = 1``), overrides included."""
        return self._inner.to_toml()

    def __reduce__(self) -> Tuple[Callable[..., System], Tuple[str]]:
        return (System.from_toml_string, (self.to_toml(),))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, System):
            return NotImplemented
        return self._inner == other._inner

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"geoswim.System is immutable (cannot set {name!r})")

    def __repr__(self) -> str:
        return f"<geoswim.System {self.name!r} (m = {self.n_shapes})>"
