"""The public :class:`Gait`: closed periodic shape paths alpha(t), t in [0, 1).

It wraps the native ``geoswim._geoswim.Gait`` (held as ``self._inner``); the
paths and their exact rates come from geoswim-core (``gait.rs``, docs/physics.md §4).

Every gait has period 1. ``to_dict()`` is the JSON object the CLI prints
under ``"gait"`` (``{"type": "circle", "center": [...], "radius": R}``, ...),
and :meth:`Gait.from_dict` reads it back, floats carried exactly.
"""

from __future__ import annotations

import operator
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _geoswim
from ._system import FloatArray

__all__ = ["Gait"]

Point = Tuple[float, float]
PointLike = Union[Tuple[float, float], Sequence[float], npt.ArrayLike]


def _pair(value: PointLike, what: str) -> Tuple[float, float]:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (2,):
        raise ValueError(f"{what} must be two numbers, got an array of shape {a.shape}")
    return (float(a[0]), float(a[1]))


def _rows(value: Any, what: str) -> list[list[float]]:
    """One list of floats per shape variable (rows may differ in length)."""
    if isinstance(value, np.ndarray):
        if value.ndim != 2:
            raise ValueError(f"{what} must be 2-D (one row per shape variable), got shape {value.shape}")
        return [[float(x) for x in row] for row in value.astype(np.float64)]
    try:
        rows = [np.asarray(row, dtype=np.float64) for row in value]
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what} must be one sequence of numbers per shape variable ({err})") from err
    for row in rows:
        if row.ndim != 1:
            raise ValueError(f"{what} must be one sequence of numbers per shape variable")
    return [[float(x) for x in row] for row in rows]


class Gait:
    """A closed, periodic shape path alpha(t) with period 1, and its exact rate.

    Create one with :meth:`circle`, :meth:`ellipse`, :meth:`fourier`,
    :meth:`polygon`, :meth:`ellipse_sweep`, :meth:`lawnmower` or
    :meth:`from_dict`. Gaits are immutable, compare equal when their kinds and
    parameters are equal, and pickle (through :meth:`to_dict`).

    Raises:
        ConfigError: a parameter is not finite, a polygon has fewer than 3
            points or zero length, ``order`` or ``loops`` is 0, or Fourier
            coefficient lists do not match the number of shape variables.
    """

    __slots__ = ("_inner",)
    _inner: _geoswim.Gait

    def __init__(self) -> None:
        raise TypeError("create a Gait with Gait.circle(...), Gait.ellipse(...), Gait.fourier(...), ...")

    @classmethod
    def _from_native(cls, inner: _geoswim.Gait) -> Gait:
        self = object.__new__(cls)
        object.__setattr__(self, "_inner", inner)
        return self

    # ----------------------------------------------------------------- constructors

    @classmethod
    def circle(cls, radius: float, center: PointLike = (0.0, 0.0)) -> Gait:
        """``alpha(t) = c + R (cos 2 pi t, sin 2 pi t)``: counter-clockwise, from angle 0."""
        return cls._from_native(_geoswim.Gait.circle(_pair(center, "center"), float(radius)))

    @classmethod
    def ellipse(cls, axes: PointLike, center: PointLike = (0.0, 0.0), tilt: float = 0.0) -> Gait:
        """``alpha(t) = c + Rot(tilt) (a cos 2 pi t, b sin 2 pi t)``.

        Args:
            axes: semi-axes (a, b).
            center: centre c.
            tilt: angle of the first axis from the alpha_1 axis, in **radians**
                (the CLI's ``--tilt`` is in degrees: pass ``math.radians(deg)``).
        """
        return cls._from_native(
            _geoswim.Gait.ellipse(_pair(center, "center"), _pair(axes, "axes"), float(tilt))
        )

    @classmethod
    def fourier(cls, mean: npt.ArrayLike, cos: Any, sin: Any) -> Gait:
        """A Fourier series per shape variable, period 1:

        ``alpha_i(t) = mean[i] + sum_n cos[i][n-1] cos(2 pi n t) + sin[i][n-1] sin(2 pi n t)``.

        Args:
            mean: (m,) means a_i0.
            cos: one row per shape variable, ``cos[i][n-1] = a_in`` (an (m, K)
                array, or m sequences of possibly different lengths).
            sin: the same layout for ``b_in``.
        """
        mean_a = np.asarray(mean, dtype=np.float64)
        if mean_a.ndim != 1:
            raise ValueError(f"mean must be 1-D (one per shape variable), got shape {mean_a.shape}")
        return cls._from_native(
            _geoswim.Gait.fourier([float(x) for x in mean_a], _rows(cos, "cos"), _rows(sin, "sin"))
        )

    @classmethod
    def polygon(cls, points: npt.ArrayLike, order: Optional[int] = None) -> Gait:
        """The closed polygon through ``points`` ((k, 2), k >= 3, closed back to the first).

        With ``order=None`` the exact polyline, run at constant speed
        (vertex phases proportional to arc length); with ``order=K`` its
        Fourier series truncated at K harmonics (closed-form coefficients).
        """
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"points must be an array of shape (k, 2), got shape {p.shape}")
        pts = [(float(a), float(b)) for a, b in p]
        return cls._from_native(
            _geoswim.Gait.polygon(pts, None if order is None else operator.index(order))
        )

    @classmethod
    def ellipse_sweep(
        cls,
        axes: PointLike,
        diagonal_axes: PointLike,
        loops: int,
        center: PointLike = (0.0, 0.0),
    ) -> Gait:
        """The ellipse sweep of thesis §4.1: an ellipse turned once through 2 pi
        per period while it runs ``loops`` times round, with semi-axes
        ``a(phi) = abar - da cos 4 phi``, ``b(phi) = bbar + db cos 4 phi``
        going from ``axes`` (first axis along alpha_1) to ``diagonal_axes``
        (first axis along a diagonal alpha_1 = +-alpha_2)."""
        return cls._from_native(
            _geoswim.Gait.ellipse_sweep(
                _pair(center, "center"),
                _pair(axes, "axes"),
                _pair(diagonal_axes, "diagonal_axes"),
                operator.index(loops),
            )
        )

    @classmethod
    def lawnmower(cls, lo: PointLike, hi: PointLike, lanes: int) -> Gait:
        """A boustrophedon polygon over [lo1, hi1] x [lo2, hi2]: ``lanes`` horizontal
        lanes climbing in alpha_2, then ``lanes`` vertical lanes back across alpha_1."""
        return cls._from_native(
            _geoswim.Gait.lawnmower(_pair(lo, "lo"), _pair(hi, "hi"), operator.index(lanes))
        )

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Gait:
        """The gait of a dict in the layout of :meth:`to_dict` (the CLI's JSON object)."""
        d = dict(d)
        kind = d.pop("type", None)
        known: Dict[str, Tuple[Callable[..., Gait], Tuple[str, ...], Dict[str, Any]]] = {
            "circle": (cls.circle, ("radius", "center"), {}),
            "ellipse": (cls.ellipse, ("axes", "center", "tilt"), {"tilt": 0.0}),
            "polygon": (cls.polygon, ("points", "order"), {"order": None}),
            "ellipse-sweep": (cls.ellipse_sweep, ("axes", "diagonal_axes", "loops", "center"), {}),
            "fourier": (cls.fourier, ("mean", "cos", "sin"), {}),
        }
        if kind not in known:
            raise ValueError(f"unknown gait type {kind!r} (known: {', '.join(known)})")
        ctor, fields, defaults = known[kind]
        unknown = set(d) - set(fields)
        if unknown:
            raise ValueError(f"unknown field(s) {sorted(unknown)} for a gait of type {kind!r}")
        missing = [f for f in fields if f not in d and f not in defaults]
        if missing:
            raise ValueError(f"a gait of type {kind!r} needs {missing}")
        return ctor(**{**defaults, **d})

    # ------------------------------------------------------------------ evaluation

    @property
    def kind(self) -> str:
        """``circle``, ``ellipse``, ``polygon``, ``ellipse-sweep`` or ``fourier``."""
        return str(self.to_dict()["type"])

    @property
    def dim(self) -> int:
        """Number of shape variables m the gait moves."""
        return self._inner.dim

    def sample(self, t: npt.ArrayLike) -> Tuple[FloatArray, FloatArray]:
        """``(alpha(t), alpha_dot(t))``, the exact path and rate.

        Returns arrays of shape (m,) for a scalar t, and of shape t.shape + (m,)
        for an array t (the last axis is the shape variable).
        """
        ta = np.asarray(t, dtype=np.float64)
        alpha, rate = self._inner.sample(ta.reshape(-1))
        m = self.dim
        return alpha.reshape(ta.shape + (m,)), rate.reshape(ta.shape + (m,))

    def reversed(self) -> Gait:
        """The same path run backwards, ``alpha'(t) = alpha(-t)``, as a Fourier series.

        Its BVI and displacement are those of the gait negated (to integration
        accuracy), its cost the same.
        """
        return Gait._from_native(self._inner.reversed())

    def to_fourier(self) -> Gait:
        """The gait as a Fourier series: exact for circles, ellipses, Fourier
        series and smoothed polygons; the first 32 harmonics otherwise."""
        return Gait._from_native(self._inner.to_fourier())

    def to_dict(self) -> Dict[str, Any]:
        """The CLI's JSON object of the gait: ``{"type": ..., <parameters>}``."""
        return self._inner.to_dict()

    # ------------------------------------------------------------ serialisation etc.

    def __reduce__(self) -> Tuple[Callable[..., Gait], Tuple[Dict[str, Any]]]:
        return (Gait.from_dict, (self.to_dict(),))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gait):
            return NotImplemented
        return self._inner == other._inner

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"geoswim.Gait is immutable (cannot set {name!r})")

    def __repr__(self) -> str:
        d = self.to_dict()
        kind = d.pop("type")
        args = ", ".join(f"{k}={v!r}" for k, v in d.items())
        return f"<geoswim.Gait {kind}({args})>"
