"""The empirical connection as a data-defined system: :class:`EmpiricalSystem`.

``System.from_empirical("out/emp/empirical.npz", metric=None)`` reads the smooth fit that
``geoswim empirical --out DIR`` stores in ``DIR/empirical.npz`` (docs/empirical.md, "The
empirical connection as a system"). Inside the support (grid cells whose four corner nodes are
supported) ``A(alpha)`` is the smooth fit; outside, every evaluation raises :class:`ShapeError`
naming the shape and the support. The CCF ``DA = -(dA2/da1 - dA1/da2) + [A1, A2]`` comes from
the spline's exact derivatives, with standard errors. The cost metric of
``cost = int sqrt(alpha_dot^T M alpha_dot) dt`` is the power metric of ``metric`` (a physical
:class:`System`) when given, else the identity.

An :class:`EmpiricalSystem` goes where a two-shape :class:`System` goes for
:class:`OptimalCoordinates`, :func:`simulate` and :func:`optimize`.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple

import numpy as np
import numpy.typing as npt

from . import _geoswim
from ._geoswim import ConfigError
from ._system import FloatArray, ConnectionGrid, RangeLike, System, _as_ranges, _as_shape

__all__ = ["EmpiricalSystem"]

_ARRAYS = (
    "alpha1",
    "alpha2",
    "supported",
    "smooth_basis",
    "smooth_coef",
    "smooth_cov",
    "smooth_residual_rms",
)


class EmpiricalSystem:
    """A data-defined system: the smooth empirical connection inside its support.

    Create one with :meth:`System.from_empirical` (or :meth:`EmpiricalSystem.from_npz`).
    Immutable; pickles (through its arrays).
    """

    __slots__ = ("_inner", "_arrays", "_metric")
    _inner: _geoswim.EmpiricalField
    _arrays: Dict[str, FloatArray]
    _metric: Optional[System]

    def __init__(self) -> None:
        raise TypeError("create an EmpiricalSystem with geoswim.System.from_empirical(path)")

    @classmethod
    def from_arrays(
        cls, arrays: Dict[str, npt.ArrayLike], metric: Optional[System] = None
    ) -> EmpiricalSystem:
        """From the arrays of ``empirical.npz`` (``alpha1``, ``alpha2``, ``supported``,
        ``smooth_basis``, ``smooth_coef``, ``smooth_cov``, ``smooth_residual_rms``; the support
        is ``smooth_supported`` when present, the fit's own, else ``supported``).

        Raises:
            ConfigError: an array is missing or has the wrong size.
        """
        if metric is not None and not isinstance(metric, System):
            raise TypeError(f"metric must be a geoswim.System or None, got {type(metric).__name__}")
        missing = [k for k in _ARRAYS if k not in arrays]
        if missing:
            raise ConfigError(
                f"the empirical archive has no array {missing[0]!r} (write it with `geoswim "
                "empirical` of this version, default --method smooth)"
            )
        kept = {k: np.array(arrays[k], dtype=np.float64) for k in _ARRAYS}
        # the fit's own support (written by geoswim empirical since issue 13), else the grid's
        if "smooth_supported" in arrays:
            kept["supported"] = np.array(arrays["smooth_supported"], dtype=np.float64)
        a1 = kept["alpha1"]
        a2 = kept["alpha2"]
        # the grid axes: 1-D, or the (n1, n2) meshgrid of geoswim connection
        ax1 = a1[:, 0] if a1.ndim == 2 else a1.ravel()
        ax2 = a2[0, :] if a2.ndim == 2 else a2.ravel()
        sup = kept["supported"]
        if sup.size != ax1.size * ax2.size:
            raise ConfigError(
                f"the empirical archive's 'supported' has {sup.size} entries, the grid is "
                f"{ax1.size} x {ax2.size}"
            )
        try:
            inner = _geoswim.EmpiricalField.from_parts(
                [float(v) for v in ax1],
                [float(v) for v in ax2],
                [bool(v) for v in sup.ravel()],
                [float(v) for v in kept["smooth_basis"].ravel()],
                [float(v) for v in kept["smooth_coef"].ravel()],
                [float(v) for v in kept["smooth_cov"].ravel()],
                [float(v) for v in kept["smooth_residual_rms"].ravel()],
                None if metric is None else metric._inner,
            )
        except ValueError as err:
            raise ConfigError(f"the empirical archive's smooth fit is invalid: {err}") from err
        self = object.__new__(cls)
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_arrays", kept)
        object.__setattr__(self, "_metric", metric)
        return self

    @classmethod
    def from_npz(
        cls, path: "str | os.PathLike[str]", metric: Optional[System] = None
    ) -> EmpiricalSystem:
        """Reads ``empirical.npz`` (see :meth:`System.from_empirical`).

        Raises:
            FileNotFoundError / OSError: the file cannot be read.
            ConfigError: not an npz archive, or an array is missing or invalid (the message
                names the file).
        """
        p = os.fspath(path)
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files if k in _ARRAYS or k == "smooth_supported"}
        except (OSError, ValueError) as err:
            if isinstance(err, (FileNotFoundError, PermissionError)):
                raise
            raise ConfigError(f"{p}: not an npz archive ({err})") from err
        try:
            return cls.from_arrays(arrays, metric)
        except ConfigError as err:
            raise ConfigError(f"{p}: {err}") from err

    # ------------------------------------------------------------------- properties

    @property
    def name(self) -> str:
        """E.g. ``"empirical (metric of piecewise)"``."""
        return self._inner.name

    @property
    def n_shapes(self) -> int:
        """Number of shape variables (2)."""
        return 2

    @property
    def metric_system(self) -> Optional[System]:
        """The system whose power metric is the cost metric (None: the identity)."""
        return self._metric

    @property
    def support(self) -> str:
        """The support in words: supported nodes, their span, the largest supported rectangle."""
        return self._inner.support

    @property
    def supported_rectangle(self) -> Optional[Tuple[Tuple[float, float], ...]]:
        """The largest rectangle of supported cells, ``((lo1, hi1), (lo2, hi2))``, or None."""
        r = self._inner.supported_rectangle
        return None if r is None else tuple(r)

    @property
    def default_range(self) -> Tuple[Tuple[float, float], ...]:
        """The largest supported rectangle (the default domain of coordinates and grids).

        Raises:
            DataError: no grid cell is supported.
        """
        r = self.supported_rectangle
        if r is None:
            raise _geoswim.DataError(f"the empirical connection has no supported region ({self.support})")
        return r

    # ------------------------------------------------------------------ evaluation

    def inside(self, alpha: npt.ArrayLike) -> bool:
        """Whether alpha lies inside the support."""
        return bool(self._inner.inside(_as_shape(alpha)))

    def connection(self, alpha: npt.ArrayLike) -> FloatArray:
        """A(alpha), shape (3, 2), ``xi = -A alpha_dot`` (ShapeError outside the support)."""
        return self._inner.connection(_as_shape(alpha))

    def metric(self, alpha: npt.ArrayLike) -> FloatArray:
        """The cost metric M(alpha), shape (2, 2)."""
        return self._inner.metric(_as_shape(alpha))

    def ccf(self, alpha: npt.ArrayLike) -> FloatArray:
        """DA(alpha), shape (3,), from the spline's exact derivatives."""
        return self._inner.value(_as_shape(alpha))["ccf"]

    def connection_stderr(self, alpha: npt.ArrayLike) -> FloatArray:
        """Standard errors of A(alpha), shape (3, 2) (the fit's block sandwich)."""
        return self._inner.value(_as_shape(alpha))["A_stderr"]

    def ccf_stderr(self, alpha: npt.ArrayLike) -> FloatArray:
        """Standard error of DA(alpha), shape (3,) (curl exactly, bracket by the delta method)."""
        return self._inner.value(_as_shape(alpha))["ccf_stderr"]

    def value(self, alpha: npt.ArrayLike) -> Dict[str, FloatArray]:
        """``A``, ``A_stderr``, ``ccf``, ``ccf_stderr`` at alpha in one evaluation."""
        return dict(self._inner.value(_as_shape(alpha)))

    def connection_grid(self, n: int, *, range: Optional[RangeLike] = None) -> ConnectionGrid:
        """A, M and DA on an n x n grid (default range: the largest supported rectangle).

        Raises:
            ShapeError: a grid point lies outside the support (the message names it).
        """
        if int(n) < 2:
            raise ValueError(f"a grid needs n >= 2 points per axis, got {n}")
        n = int(n)
        ranges = _as_ranges(range, 2) or list(self.default_range)
        ax = [np.linspace(lo, hi, int(n)) for lo, hi in ranges]
        a1, a2 = np.meshgrid(ax[0], ax[1], indexing="ij")
        A = np.empty((n, n, 3, 2))
        M = np.empty((n, n, 2, 2))
        D = np.empty((n, n, 3))
        for i, j in np.ndindex(n, n):
            at = np.array([a1[i, j], a2[i, j]])
            v = self._inner.value(at)
            A[i, j] = v["A"]
            D[i, j] = v["ccf"]
            M[i, j] = self._inner.metric(at)
        return ConnectionGrid(alpha1=a1, alpha2=a2, A=A, metric=M, ccf=D)

    # ------------------------------------------------- uncertainty and prediction

    def optimal_uncertainty(
        self,
        *,
        fe_nodes: int = 21,
        draws: int = 48,
        seed: int = 13,
        range: Optional[RangeLike] = None,
    ) -> Dict[str, Any]:
        """A_opt, DA_opt and beta of the data on the fit's grid, with bootstrap standard errors.

        ``draws`` coefficient vectors are drawn from the smooth fit's covariance; each gives its
        own optimal coordinates on the same rectangle (default: the largest supported one) and
        finite-element grid, and the standard error of every entry is the spread over the draws
        (docs/empirical.md). The same arrays as ``empirical.npz``'s ``A_opt``,
        ``A_opt_stderr``, ``ccf_opt``, ``ccf_opt_stderr``, ``beta_opt``, ``beta_opt_stderr``,
        ``ccf_stderr_bootstrap`` (grid shape (n1, n2, ...), NaN outside the rectangle), plus
        ``alpha1``, ``alpha2``, ``inside``, ``domain``, ``reference``, ``draws_used``.

        Raises:
            DataError: no supported rectangle (give ``range``), or too few draws succeeded.
            ShapeError: ``range`` leaves the support.
        """
        ranges = _as_ranges(range, 2)
        return dict(
            _geoswim.empirical_optimal(
                self._inner,
                fe_nodes=int(fe_nodes),
                draws=int(draws),
                seed=int(seed),
                ranges=ranges,
            )
        )

    def predict_holdout(
        self,
        log: "str | os.PathLike[str] | Dict[str, Any]",
        *,
        rig: Optional[Dict[str, Any]] = None,
        base_frame: Optional[str] = None,
        lenient: bool = False,
        draws: int = 200,
        seed: int = 14,
    ) -> Dict[str, Any]:
        """Predicts a held-out log (a path or a log dict): the body velocity ``-A(alpha)
        alpha_dot`` with its predictive sd, and the trajectory through SE(2), restarted from the
        measured pose after every frame without a prediction (NaN: a gap, never bridged), with
        a Monte Carlo sd (coefficient draws plus the unexplained motion as a random walk).

        Returns the arrays of ``holdout.npz`` (``time``, ``measured_velocity``,
        ``predicted_velocity``, ``velocity_sd``, ``measured_pose``, ``predicted_pose``,
        ``pose_sd``, ``run``; poses as (x/L, y/L, theta)) and ``summary`` (the ``holdout``
        object of ``empirical.json``).

        Raises:
            DataError: no frame lies inside the support, or the log cannot be read.
        """
        source: Any = log if isinstance(log, dict) else os.fspath(log)
        return dict(
            _geoswim.empirical_holdout(
                self._inner,
                source,
                rig=rig,
                base_frame=base_frame,
                lenient=bool(lenient),
                draws=int(draws),
                seed=int(seed),
            )
        )

    # ------------------------------------------------------------ serialisation etc.

    def __reduce__(self) -> Tuple[Any, Tuple[Dict[str, FloatArray], Optional[System]]]:
        return (EmpiricalSystem.from_arrays, (self._arrays, self._metric))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"geoswim.EmpiricalSystem is immutable (cannot set {name!r})")

    def __repr__(self) -> str:
        return f"<geoswim.EmpiricalSystem {self.name!r}: {self.support}>"

