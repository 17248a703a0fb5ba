"""Measured motion (:func:`load_trial`) and the empirical local connection
(:func:`empirical`, docs/interfaces.md section 6, docs/physics.md section 5), computed by
geoswim-datadriven exactly as ``geoswim empirical`` computes them.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _geoswim
from ._logs import BoolArray, IntArray, Log, Markers, Rig, RigLike, U8Array, UIntArray, _rig_dict
from ._system import FloatArray, StrPath, System

__all__ = ["EmpiricalResult", "EmpiricalResultNd", "Trial", "empirical", "load_trial"]

LogLike = Union[StrPath, Log]
"""A log: the path of a recording (any format ``geoswim convert`` reads), or a :class:`Log`."""

QUALITY_INTERPOLATED = 1
QUALITY_LABEL_REPAIRED = 2
QUALITY_EDGE = 4
QUALITY_EXCLUDED = 8


def _source(log: LogLike) -> Any:
    if isinstance(log, Log):
        return log._source()
    return os.fspath(log)


@dataclass(frozen=True, eq=False)
class Trial:
    """One recording taken to measured motion: file -> markers -> cleaning (time
    order, duplicates, z up, gaps <= 3 frames filled) -> shape, pose and their
    rates (Savitzky-Golay smoothing differentiator).

    Attributes:
        path: the file.
        rig: the rig used.
        markers: the cleaned markers (None for a log read from ``/geoswim/state``).
        clean_report: ``axis_map``, ``up_axis_source``, ``planarity``,
            ``duplicates_dropped``, ``reordered``, ``filled``, ``frame_flags``, ``warnings``.
        stamps_ns: (n,) int64 ns; frame_numbers: (n,) uint64; times: (n,) s from the first frame.
        alpha: (n, m) smoothed shape (curvature x body length, i.e. rad per body
            length, for circle fits; joint angles in rad for link chains).
        alpha_dot: (n, m) shape velocity per second.
        pose: (n, 3) smoothed pose of the base frame: x, y [m], theta [rad, unwrapped].
        body_velocity: (n, 3) body-frame velocity (v_x, v_y [m/s], omega [rad/s]).
        xi: (n, 3) body velocity in the model's units (v_x/L, v_y/L [body lengths/s],
            omega [rad/s]), the regressand of :func:`empirical`.
        stretch: (n, actuators) measured stretch lambda (raw).
        arc_length: (n, actuators) physical arc length per actuator, metres.
        quality: (n,) uint8 bits (1 interpolated, 2 label repaired, 4 smoother edge, 8 excluded).
        usable: (n,) frames that enter a fit (no edge/excluded bit, all finite).
        body_length_m: the rig's body length L, metres.
    """

    path: str
    rig: Rig
    markers: Optional[Markers]
    clean_report: Dict[str, Any]
    stamps_ns: IntArray
    frame_numbers: UIntArray
    times: FloatArray
    alpha: FloatArray
    alpha_dot: FloatArray
    pose: FloatArray
    body_velocity: FloatArray
    xi: FloatArray
    stretch: FloatArray
    arc_length: FloatArray
    quality: U8Array
    usable: BoolArray
    body_length_m: float

    def __len__(self) -> int:
        return int(self.stamps_ns.shape[0])


def load_trial(
    path: LogLike,
    rig: Optional[RigLike] = None,
    base_frame: str = "center",
    lenient: bool = False,
) -> Trial:
    """Load one recording as ``geoswim empirical`` does (``--rig`` overrides the
    log's ``geoswim.rig`` record; ``base_frame`` is the body frame measured:
    ``center`` or ``com-mean``; the others are not measured from markers;
    ``lenient`` accepts known, harmless deviations of a recording from its format,
    like ``geoswim empirical --lenient``: a Motive CSV whose time column disagrees
    with frame / rate is read by its frame numbers, with a warning).

    Raises:
        FileNotFoundError, PermissionError, OSError; LogError; RigError (no rig,
        or a bad one); DataError (a rig marker the recording lacks, too few frames).
    """
    d = _geoswim.load_trial(_source(path), _rig_dict(rig), base_frame, lenient)
    return Trial(
        path=d["path"],
        rig=Rig._from_native(d["rig"]),
        markers=None if d["markers"] is None else Markers._from_native(d["markers"]),
        clean_report=dict(d["clean_report"]),
        stamps_ns=d["stamps_ns"],
        frame_numbers=d["frame_numbers"],
        times=d["times"],
        alpha=d["alpha"],
        alpha_dot=d["alpha_dot"],
        pose=d["pose"],
        body_velocity=d["body_velocity"],
        xi=d["xi"],
        stretch=d["stretch"],
        arc_length=d["arc_length"],
        quality=d["quality"],
        usable=d["usable"],
        body_length_m=float(d["body_length_m"]),
    )


class EmpiricalResult:
    """The empirical local connection on an N1 x N2 node grid (``[i, j]`` at
    ``(alpha1[i], alpha2[j])``), as in the CLI's ``empirical.npz``.

    Model: ``xi = -A(alpha) alpha_dot`` with xi = (v_x/L, v_y/L, omega). At each
    node alpha0 the six-term regression, for each row r of (x, y, theta),

        ``xi_r = -(A_r1 + dA_r1/dalpha . delta) alpha_dot_1 - (A_r2 + dA_r2/dalpha . delta) alpha_dot_2``,
        ``delta = alpha - alpha0``,

    is fitted by least squares over the k nearest samples, k growing from
    ``k_min`` until the Gram matrix ``G = sum alpha_dot alpha_dot^T`` has
    ``rcond = 1 / (||G||_1 ||G^-1||_1) >= tau`` (and the design is well conditioned),
    within ``max_radius``; other nodes are unsupported (NaN).

    Attributes:
        alpha1: (N1,), alpha2: (N2,) node coordinates.
        A: (N1, N2, 3, 2) local connection; NaN where unsupported.
        gradient: (N1, N2, 3, 2, 2) ``dA_rc/dalpha_l``.
        supported: (N1, N2) bool.
        support: (N1, N2) str: ``supported``, ``too-few-samples``, ``low-rcond``, ``singular`` (``imprecise``: an m-D smooth fit's own support).
        k: (N1, N2) int64 neighbourhood sizes; radius: (N1, N2) neighbourhood radius.
        rcond: (N1, N2) rcond of G.
        stderr: (N1, N2, 3, 2) standard errors of A.
        residual_rms: (N1, N2, 3) residual RMS per component.
        ccf: (N1, N2, 3) ``DA = -(dA_2/dalpha_1 - dA_1/dalpha_2) + [A_1, A_2]`` from the fit.
        n_samples: samples fitted; logs: one summary dict per log.
        estimator: ``"knn"`` (also for the square window, whose ``settings`` say ``window``)
            or ``"smooth"`` (the spline fit on the grid: A, stderr, gradient and ccf are the
            spline's; k, radius and rcond describe the data disc of its support).
        summary: the CLI's ``empirical.json`` for the same logs and settings without ``files``
            and ``holdout`` (the same library struct serialised): ``grid``, ``settings``,
            ``supported``, ``unsupported``, ``advice`` (poor support); with
            ``method="smooth"`` also ``smooth`` (the spline fit), ``knn`` (the kNN beside it)
            and ``optimal`` (the data's optimal coordinates); with ``system`` the comparisons
            ``model_comparison``, ``model_comparison_knn`` and ``model_comparison_optimal``.

    Pickles (the fit is rebuilt exactly from its arrays).
    """

    __slots__ = (
        "_native",
        "logs",
        "alpha1",
        "alpha2",
        "A",
        "gradient",
        "supported",
        "support",
        "k",
        "radius",
        "rcond",
        "stderr",
        "residual_rms",
        "ccf",
        "n_samples",
        "settings",
        "estimator",
        "summary",
    )

    _SUPPORT = np.array(["supported", "too-few-samples", "low-rcond", "singular", "imprecise"])

    def __init__(
        self,
        native: _geoswim.EmpiricalConnection,
        logs: List[Dict[str, Any]],
        summary: Dict[str, Any],
    ) -> None:
        a = native.arrays()
        self._native = native
        self.logs: List[Dict[str, Any]] = logs
        self.alpha1: FloatArray = a["alpha1"]
        self.alpha2: FloatArray = a["alpha2"]
        self.A: FloatArray = a["A"]
        self.gradient: FloatArray = a["gradient"]
        self.supported: BoolArray = a["supported"]
        self.support: npt.NDArray[np.str_] = self._SUPPORT[a["support_code"]]
        self.k: IntArray = a["k"]
        self.radius: FloatArray = a["radius"]
        self.rcond: FloatArray = a["rcond"]
        self.stderr: FloatArray = a["stderr"]
        self.residual_rms: FloatArray = a["residual_rms"]
        self.ccf: FloatArray = a["ccf"]
        self.n_samples: int = int(a["n_samples"])
        self.settings: Dict[str, Any] = dict(a["settings"])
        self.summary: Dict[str, Any] = summary
        self.estimator: str = "smooth" if summary["estimator"] == "smooth" else "knn"

    def predict(self, alpha: npt.ArrayLike, alpha_dot: npt.ArrayLike) -> FloatArray:
        """The predicted body velocity ``xi = -A(alpha) alpha_dot``, shape (..., 3).

        ``alpha`` and ``alpha_dot`` are (..., 2) and broadcast together; A is
        bilinear between the four nodes of alpha's cell. NaN where alpha lies
        outside the grid or a corner node is unsupported.
        """
        a = np.asarray(alpha, dtype=np.float64)
        d = np.asarray(alpha_dot, dtype=np.float64)
        if a.shape[-1:] != (2,) or d.shape[-1:] != (2,):
            raise ValueError(
                f"alpha and alpha_dot must have shape (..., 2), got {a.shape} and {d.shape}"
            )
        a, d = np.broadcast_arrays(a, d)
        lead = a.shape[:-1]
        out = self._native.predict(a.reshape(-1, 2), d.reshape(-1, 2))
        return out.reshape(lead + (3,))

    def connection_at(self, alpha: npt.ArrayLike) -> FloatArray:
        """A(alpha), shape (..., 3, 2), bilinear between nodes; NaN outside the support."""
        a = np.asarray(alpha, dtype=np.float64)
        if a.shape[-1:] != (2,):
            raise ValueError(f"alpha must have shape (..., 2), got {a.shape}")
        return self._native.connection_at(a.reshape(-1, 2)).reshape(a.shape[:-1] + (3, 2))

    def to_dict(self) -> Dict[str, Any]:
        """A copy of :attr:`summary`: the CLI's ``empirical.json`` without ``files`` and
        ``holdout`` (``convention``, ``units``, ``logs``, ``samples``, ``grid``, ``settings``,
        ``estimator``, ``supported``, ``unsupported``, and ``smooth``, ``knn``, ``optimal``,
        ``model_comparison*``, ``advice`` when they apply)."""
        d: Dict[str, Any] = copy.deepcopy(self.summary)
        return d

    def arrays(self) -> Dict[str, Any]:
        """The arrays of ``empirical.npz`` by name (``alpha1``, ``alpha2``, ``A``,
        ``supported``, ``k``, ``radius``, ``rcond``, ``stderr``, ``residual_rms``,
        ``gradient``, ``ccf``)."""
        return {
            "alpha1": self.alpha1,
            "alpha2": self.alpha2,
            "A": self.A,
            "supported": self.supported,
            "k": self.k,
            "radius": self.radius,
            "rcond": self.rcond,
            "stderr": self.stderr,
            "residual_rms": self.residual_rms,
            "gradient": self.gradient,
            "ccf": self.ccf,
        }

    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        return (_rebuild, (self._native.arrays(), self.logs, self.summary))

    def __repr__(self) -> str:
        n = int(self.supported.sum())
        return (
            f"<geoswim.EmpiricalResult {self.alpha1.size}x{self.alpha2.size} nodes, "
            f"{n} supported, {self.n_samples} samples>"
        )


def _rebuild(
    state: Dict[str, Any], logs: List[Dict[str, Any]], summary: Dict[str, Any]
) -> EmpiricalResult:
    return EmpiricalResult(_geoswim.EmpiricalConnection.from_arrays(state), logs, summary)


class EmpiricalResultNd(EmpiricalResult):
    """The empirical connection of a recording of m != 2 shape variables on its n^m node grid
    (C order: the first shape variable varies slowest), the numbers of ``geoswim empirical``'s
    ``empirical.npz`` and ``empirical.json`` for the same logs and settings (docs/interfaces.md
    section 6, "Shape spaces of m != 2 dimensions").

    Estimators: ``method="smooth"`` the tensor-product spline fit (3 m (segments + 3)^m unknowns)
    with the rcond-adaptive kNN beside it (the CLI's default), ``method="knn"`` the kNN alone:
    at each node ``xi_r = -sum_j (A_rj + dA_rj/dalpha . delta) alpha_dot_j``, m + m^2 unknowns
    per component, k from ``max(k_min, m + m^2)`` until the shape velocities span all m
    directions (rcond >= tau).

    Attributes (of the primary estimate: the smooth fit's, or the kNN's for ``knn``):
        shape_variables: m.
        estimator: ``"smooth"`` or ``"knn"``.
        alpha: (P, m) the nodes, P = n^m; axes: the m node coordinates per axis, (n,) each.
        alpha1, alpha2: the first and second axis (alpha2 empty for m = 1).
        A: (n, ..., n, 3, m) local connection, NaN where unsupported; stderr: its standard errors.
        gradient: (n, ..., n, 3, m, m) ``dA_rj/dalpha_l``.
        ccf: (n, ..., n, pairs, 3) DA of every pair (i, j), i < j, lexicographic
            (``ccf_pairs``, 1-based); ccf_stderr: its standard errors.
        supported: (n, ..., n) bool; support: its reason as :class:`EmpiricalResult`'s.
        k, rcond: (n, ..., n) samples near the node (the kNN: neighbours) and the direction
            test's rcond; radius, residual_rms (n, ..., n, 3): the neighbourhood (the smooth
            fit: its reach) and the residual RMS per component.
        n_samples, settings, logs: as :class:`EmpiricalResult`.

    :meth:`arrays` has every array of ``empirical.npz`` (``A_knn``, ``smooth_coef``, ...);
    :meth:`to_dict` (a copy of ``summary``) is ``empirical.json`` without ``files`` and
    ``holdout`` (``comparison`` null without ``system``; with it ``arrays()`` has ``A_model``). :meth:`predict` and
    :meth:`connection_at` are 2-D. Pickles.
    """

    __slots__ = ("shape_variables", "alpha", "axes", "ccf_stderr", "ccf_pairs", "_fitted")

    def __init__(self, fitted: Dict[str, Any], logs: List[Dict[str, Any]]) -> None:
        arrays: Dict[str, FloatArray] = dict(fitted["arrays"])
        summary: Dict[str, Any] = dict(fitted["summary"])
        m = int(summary["shape_variables"])
        smooth = summary["estimator"] == "smooth"
        self._fitted: Dict[str, Any] = {
            "arrays": arrays, "summary": summary, "support_code": fitted["support_code"],
            "radius": fitted["radius"], "residual_rms": fitted["residual_rms"],
            "rcond": fitted["rcond"], "gradient": fitted["gradient"],
        }
        self.logs = logs
        self.shape_variables: int = m
        self.estimator: str = str(summary["estimator"])
        self.alpha: FloatArray = arrays["alpha"]
        n = int(summary["grid"]["nodes"])
        grid = self.alpha.reshape((n,) * m + (m,))
        self.axes: Tuple[FloatArray, ...] = tuple(
            np.ascontiguousarray(grid[(0,) * d + (slice(None),) + (0,) * (m - 1 - d) + (d,)])
            for d in range(m)
        )
        self.alpha1 = self.axes[0]
        self.alpha2 = self.axes[1] if m > 1 else np.empty(0)

        def pick(smooth_name: str, knn_name: str) -> FloatArray:
            return arrays[smooth_name if smooth else knn_name]

        self.A = pick("A", "A_knn")
        self.stderr = pick("A_stderr", "A_knn_stderr")
        self.ccf = pick("ccf", "ccf_knn")
        self.ccf_stderr: FloatArray = pick("ccf_stderr", "ccf_knn_stderr")
        self.supported = pick("supported", "supported_knn") > 0.5
        self.k = pick("k", "k_knn").astype(np.int64)
        self.gradient = fitted["gradient"]
        self.rcond = fitted["rcond"]
        self.support = self._SUPPORT[fitted["support_code"]]
        self.radius = fitted["radius"]
        self.residual_rms = fitted["residual_rms"]
        self.ccf_pairs: IntArray = np.array(
            [(i + 1, j + 1) for i in range(m) for j in range(i + 1, m)], dtype=np.int64
        ).reshape(-1, 2)
        self.n_samples = int(summary["samples"])
        self.settings = dict(summary["settings"])
        self.summary = summary

    def predict(self, alpha: npt.ArrayLike, alpha_dot: npt.ArrayLike) -> FloatArray:
        """2-D only (raises ValueError): evaluate ``A`` at the nodes for m != 2."""
        raise ValueError(
            f"predict interpolates a 2-D grid; this result has {self.shape_variables} shape "
            "variables (use A at the nodes alpha)"
        )

    def connection_at(self, alpha: npt.ArrayLike) -> FloatArray:
        """2-D only (raises ValueError): evaluate ``A`` at the nodes for m != 2."""
        raise ValueError(
            f"connection_at interpolates a 2-D grid; this result has {self.shape_variables} shape "
            "variables (use A at the nodes alpha)"
        )

    def to_dict(self) -> Dict[str, Any]:
        """``empirical.json`` of ``geoswim empirical`` for the same logs and settings, without
        ``files`` and ``holdout`` (``comparison`` null without ``system``)."""
        summary: Dict[str, Any] = copy.deepcopy(self._fitted["summary"])
        return summary

    def arrays(self) -> Dict[str, Any]:
        """Every array of the CLI's ``empirical.npz`` by name (module docs of
        geoswim_datadriven::empirical_nd; ``supported*`` and ``k*`` as 0/1 and counts)."""
        return dict(self._fitted["arrays"])

    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        return (EmpiricalResultNd, (self._fitted, self.logs))

    def __repr__(self) -> str:
        return (
            f"<geoswim.EmpiricalResultNd m={self.shape_variables}, {self.alpha.shape[0]} nodes, "
            f"{int(self.supported.sum())} supported ({self.estimator}), {self.n_samples} samples>"
        )


def _range(rng: Any) -> Optional[List[Tuple[float, float]]]:
    if rng is None:
        return None
    r = np.asarray(rng, dtype=np.float64)
    if r.shape == (2,):
        return [(float(r[0]), float(r[1]))]
    if r.ndim == 2 and r.shape[1] == 2 and r.shape[0] >= 1:
        return [(float(lo), float(hi)) for lo, hi in r]
    raise ValueError(
        f"range must be (lo, hi) or one (lo, hi) per shape variable, ((lo1, hi1), (lo2, hi2), ...), "
        f"got shape {r.shape}"
    )


def empirical(
    logs: Union[LogLike, Sequence[LogLike]],
    grid: int = 21,
    range: Any = None,
    rcond: float = 0.7,
    k_min: int = 6,
    max_radius: Optional[float] = None,
    method: str = "knn",
    rig: Optional[RigLike] = None,
    base_frame: Optional[str] = None,
    lenient: bool = False,
    system: Optional[System] = None,
) -> EmpiricalResult:
    """Regress the local connection from motion-capture logs: ``geoswim empirical
    --data LOG ... --grid N --rcond TAU`` (bit for bit the arrays of its ``empirical.npz``).

    Every usable frame of every log (see :class:`Trial`) is a sample
    (alpha, alpha_dot, xi); see :class:`EmpiricalResult` for the regression. Recordings of
    m != 2 shape variables (link chains, three or more modes; m >= 1) give an
    :class:`EmpiricalResultNd` on the n^m grid: ``method="knn"`` is ``geoswim empirical
    --method knn``, ``method="smooth"`` the CLI's default (the spline fit, the kNN beside it);
    its :meth:`~EmpiricalResultNd.to_dict` is the CLI's ``empirical.json`` and its
    :meth:`~EmpiricalResultNd.arrays` the CLI's ``empirical.npz``.

    Args:
        logs: paths (any format ``geoswim convert`` reads) or :class:`Log` objects.
        grid: nodes per axis.
        range: ``(lo, hi)`` for every axis or one ``(lo, hi)`` per shape variable
            (``((lo1, hi1), (lo2, hi2), ...)``); default the samples' bounding box.
        rcond: threshold tau in (0, 1] of ``rcond(G) = 1 / (||G||_1 ||G^-1||_1)``.
        k_min: smallest neighbourhood (>= 6).
        max_radius: largest neighbourhood radius (default: the grid spacing).
        method: ``"knn"`` (rcond-adaptive), ``"window"`` (sysplotter's square
            window of 0.9 grid spacings; 2-D only) or ``"smooth"`` (the CLI's default: the
            tensor-product spline fit with a cross-validated penalty, docs/empirical.md, on the
            grid; for m = 2 its arrays are the CLI's ``A``, ``stderr``, ``ccf``, ... and
            ``k``/``radius``/``rcond`` describe the data disc of each node's support; for
            m != 2 with the kNN beside it). For the 2-D smooth fit as a system (optimal
            coordinates, simulation, optimisation) use ``System.from_empirical`` on the
            CLI's ``empirical.npz``.
        rig: overrides the logs' ``geoswim.rig`` records.
        base_frame: body frame measured (``center`` by default; the CLI uses the
            ``--system``'s base frame).
        lenient: ``--lenient`` (see :func:`load_trial`).
        system: ``--system``: a model (a physical :class:`System`) whose fields the summary
            compares with (``model_comparison*`` for m = 2, ``comparison`` for m != 2); its
            base frame is the body frame measured unless ``base_frame`` is given.

    Raises:
        DataError (too few usable samples, logs of different dimensions), ConfigError (a bad
        setting: ``window`` for m != 2, a range of the wrong length, a
        grid of more than 10^6 nodes), ValueError (a range that is not pairs), and the errors
        of :func:`load_trial`.
    """
    items: Sequence[LogLike]
    if isinstance(logs, (str, os.PathLike, Log)):
        items = [logs]
    else:
        items = list(logs)
    native, summaries = _geoswim.empirical(
        [_source(x) for x in items],
        grid=grid,
        range=_range(range),
        rcond=float(rcond),
        k_min=k_min,
        max_radius=None if max_radius is None else float(max_radius),
        method=method,
        rig=_rig_dict(rig),
        base_frame=base_frame,
        lenient=lenient,
        system=None if system is None else system._inner,
    )
    logs_out = [dict(s) for s in summaries]
    if "connection" in native:
        return EmpiricalResult(native["connection"], logs_out, dict(native["summary"]))
    return EmpiricalResultNd(native, logs_out)
