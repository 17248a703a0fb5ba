"""Figures of geoswim results with matplotlib (an optional dependency: ``pip install matplotlib``).

The same figures as the CLI's files, as matplotlib :class:`~matplotlib.figure.Figure` objects a
notebook shows and a script restyles or saves:

- :func:`connection`: the vector fields of the rows of ``-A`` over the shape plane
  (``xi = -A alpha_dot``; the CLI's ``connection_{x,y,theta}.png``), of a model's grid or of the
  data's :class:`EmpiricalResult` (with the model's arrows beneath: ``model=system``);
- :func:`ccf`: the constraint curvature ``DA`` per component, on a colour scale symmetric about
  zero (``ccf_{x,y,theta}.png``);
- :func:`metric`: the power metric's unit-cost ellipses ``{d : d^T M d = r^2}`` (``metric.png``);
- :func:`gait`: a gait's shape path over one CCF component (the CBVI is the CCF integrated over
  the region the path encloses);
- :func:`trajectory`: the body's path ``g(t)`` in the plane, body and optimal coordinates;
- :func:`write_connection_figures`: the CLI's connection figures, by the CLI's file names.

Every function draws the arrays of the result as they are (no resampling but the quiver's
sub-grid), so what a figure shows is what the result holds.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

try:
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse
except ImportError as e:  # pragma: no cover - exercised only without matplotlib
    raise ImportError(
        "geoswim.plot draws with matplotlib, which is not installed: pip install matplotlib"
    ) from e

from ._gait import Gait

if TYPE_CHECKING:
    from ._empirical import EmpiricalResult
    from ._simulate import SimulationResult
    from ._system import ConnectionGrid, System

FloatArray = npt.NDArray[np.float64]
#: What the field figures draw: a model's grid or the data's empirical connection.
GridLike = Union["ConnectionGrid", "EmpiricalResult"]

__all__ = [
    "ROWS",
    "ccf",
    "connection",
    "gait",
    "metric",
    "trajectory",
    "write_connection_figures",
]

#: The rows of A and components of the CCF, as the CLI names them in its files.
ROWS = ("x", "y", "theta")
_SYMBOLS = ("x", "y", "θ")


class _Mesh:
    """The nodes and fields of a grid result, whatever its kind: a :class:`ConnectionGrid`
    ((n, n) node arrays) or an :class:`EmpiricalResult` ((N1,) and (N2,) axes, NaN where
    unsupported)."""

    def __init__(self, grid: GridLike) -> None:
        a = np.asarray(grid.A)
        if a.ndim != 4 or a.shape[2] != 3 or a.shape[3] != 2:
            raise ValueError(
                "geoswim.plot draws two shape variables: A must have shape (n1, n2, 3, 2), "
                f"got {a.shape} (for m != 2 take a slice: System.connection_grid(n, slice=(i, j)))"
            )
        a1, a2 = np.asarray(grid.alpha1), np.asarray(grid.alpha2)
        if a1.ndim == 1:
            a1, a2 = np.meshgrid(a1, a2, indexing="ij")
        self.alpha1: FloatArray = a1
        self.alpha2: FloatArray = a2
        self.A: FloatArray = a
        self.ccf: FloatArray = np.asarray(grid.ccf)
        self.metric: Optional[FloatArray] = (
            np.asarray(grid.metric) if hasattr(grid, "metric") else None
        )


def _rows(row: Union[None, int, str]) -> List[int]:
    if row is None:
        return [0, 1, 2]
    if isinstance(row, str):
        if row not in ROWS:
            raise ValueError(f"row must be one of {ROWS} or 0, 1, 2, got {row!r}")
        return [ROWS.index(row)]
    if row not in (0, 1, 2):
        raise ValueError(f"row must be one of {ROWS} or 0, 1, 2, got {row!r}")
    return [int(row)]


def _subgrid(n: int, arrows: int) -> np.ndarray:
    """Indices of at most ``arrows`` evenly spread nodes of an axis of n, both ends kept: the
    CLI's choice, round(k (n - 1) / (arrows - 1)) with halves rounded up."""
    if arrows < 2:
        raise ValueError(f"arrows must be >= 2, got {arrows}")
    if n <= arrows:
        return np.arange(n)
    k = np.arange(arrows)
    return np.unique(np.floor(k * (n - 1) / (arrows - 1) + 0.5).astype(int))


def _panels(count: int, title: Optional[str]) -> tuple[Figure, Sequence[Any]]:
    fig = Figure(figsize=(4.2 * count, 4.0), layout="constrained")
    axes = fig.subplots(1, count, squeeze=False)[0]
    if title:
        fig.suptitle(title)
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlabel("α₁")
        ax.set_ylabel("α₂")
    return fig, list(axes)


def connection(
    grid: GridLike,
    row: Union[None, int, str] = None,
    *,
    arrows: int = 21,
    model: Optional["System"] = None,
    title: Optional[str] = None,
) -> Figure:
    """The vector fields ``-A_row`` over the shape plane, one panel per row (all three by default).

    ``xi_row = -A_row . alpha_dot``: a shape change along an arrow moves the body forward in that
    component at the rate the arrow's length gives. ``arrows`` nodes per axis (at most) carry an
    arrow, spread evenly over the grid and always including both ends. ``grid`` is a model's
    :class:`ConnectionGrid` or the data's :class:`EmpiricalResult` (unsupported nodes, NaN, get
    no arrow); with ``model`` (a :class:`System`) its ``-A_row`` at the same nodes is drawn
    beneath in grey, on the same arrow scale (the second quiver of each panel).
    """
    mesh = _Mesh(grid)
    rows = _rows(row)
    sub = np.ix_(_subgrid(mesh.A.shape[0], arrows), _subgrid(mesh.A.shape[1], arrows))
    x, y = mesh.alpha1[sub], mesh.alpha2[sub]
    model_a = None
    if model is not None:
        model_a = np.array(
            [model.connection([float(p), float(q)]) for p, q in zip(x.ravel(), y.ravel())]
        ).reshape(x.shape + (3, 2))
    # one arrow scale per panel for data and model: the longest arrow spans 0.9 node spacings
    spacing = min(
        float(np.min(np.diff(x[:, 0]))) if x.shape[0] > 1 else 1.0,
        float(np.min(np.diff(y[0, :]))) if y.shape[1] > 1 else 1.0,
    )
    fig, axes = _panels(len(rows), title)
    for ax, r in zip(axes, rows):
        u = -mesh.A[..., r, 0][sub]
        v = -mesh.A[..., r, 1][sub]
        fields = [(u, v)]
        if model_a is not None:
            fields.append((-model_a[..., r, 0], -model_a[..., r, 1]))
        lengths = np.concatenate([np.hypot(a, b).ravel() for a, b in fields])
        longest = float(np.nanmax(lengths)) if np.isfinite(lengths).any() else 0.0
        scale = longest / (0.9 * spacing) if longest > 0 else 1.0
        style = {"angles": "xy", "scale_units": "xy", "scale": scale, "pivot": "middle"}
        ax.quiver(x, y, u, v, label="data" if model_a is not None else None, **style)
        if model_a is not None:
            ax.quiver(x, y, *fields[1], color="0.6", label="model", zorder=0, **style)
            ax.legend(loc="upper right", fontsize="small")
        ax.set_title(f"−A_{_SYMBOLS[r]} (ξ_{_SYMBOLS[r]} = −A_{_SYMBOLS[r]} · dα/dt)")
    return fig


def ccf(
    grid: GridLike,
    row: Union[None, int, str] = None,
    *,
    title: Optional[str] = None,
    limit: Optional[float] = None,
) -> Figure:
    """The constraint curvature ``DA_row`` as a colour map, one panel per component.

    The colour scale is symmetric about zero: ``±limit`` (default the largest |DA| of the
    components drawn), so the sign of the net motion a loop produces reads off the colour. To
    draw the data's CCF on the model's scale (thesis figs 4.6–4.7), pass the model grid's
    ``limit=float(abs(model_grid.ccf).max())``; unsupported nodes (NaN) stay blank.
    """
    mesh = _Mesh(grid)
    rows = _rows(row)
    values = [np.ma.masked_invalid(mesh.ccf[..., r]) for r in rows]
    if limit is None:
        finite = [np.abs(v.compressed()) for v in values]
        limit = max((float(f.max()) for f in finite if f.size), default=1.0) or 1.0
    if not (np.isfinite(limit) and limit > 0):
        raise ValueError(f"limit must be finite and > 0, got {limit}")
    fig, axes = _panels(len(rows), title)
    for ax, r, v in zip(axes, rows, values):
        quad = ax.pcolormesh(
            mesh.alpha1, mesh.alpha2, v, cmap="RdBu_r", vmin=-limit, vmax=limit, shading="nearest"
        )
        fig.colorbar(quad, ax=ax, label=f"DA_{_SYMBOLS[r]}")
        ax.set_title(f"constraint curvature DA_{_SYMBOLS[r]}")
    return fig


def metric(
    grid: "ConnectionGrid", *, ellipses: int = 9, title: Optional[str] = None
) -> Figure:
    """Unit-cost shape changes: at ``ellipses`` nodes per axis, the set ``{d : d^T M d = r^2}``.

    One radius r for every ellipse, chosen so that the widest fits its cell: a small ellipse is
    an expensive direction of shape change, a long one a cheap direction.
    """
    mesh = _Mesh(grid)
    if mesh.metric is None:
        raise ValueError(
            f"metric draws a model's power metric; a {type(grid).__name__} has none "
            "(use System.connection_grid)"
        )
    n = mesh.metric.shape[0]
    pick = _subgrid(n, ellipses)
    fig, axes = _panels(1, title)
    ax = axes[0]
    spacing = min(
        float(np.ptp(mesh.alpha1[:, 0])), float(np.ptp(mesh.alpha2[0, :]))
    ) / max(len(pick) - 1, 1)
    shapes = []
    for i in pick:
        for j in pick:
            m = np.asarray(mesh.metric[i, j], dtype=np.float64)
            w, vecs = np.linalg.eigh(0.5 * (m + m.T))
            if not np.all(np.isfinite(w)) or w.min() <= 0:
                continue
            # semi-axes of d^T M d = 1 are 1/sqrt(w) along the eigenvectors
            shapes.append((i, j, 1.0 / np.sqrt(w), vecs))
    if shapes:
        widest = max(float(s[2].max()) for s in shapes)
        scale = 0.45 * spacing / widest
        for i, j, semi, vecs in shapes:
            angle = float(np.degrees(np.arctan2(vecs[1, 0], vecs[0, 0])))
            ax.add_patch(
                Ellipse(
                    (float(mesh.alpha1[i, j]), float(mesh.alpha2[i, j])),
                    width=2 * scale * float(semi[0]),
                    height=2 * scale * float(semi[1]),
                    angle=angle,
                    fill=False,
                )
            )
    ax.set_xlim(float(mesh.alpha1.min()) - spacing / 2, float(mesh.alpha1.max()) + spacing / 2)
    ax.set_ylim(float(mesh.alpha2.min()) - spacing / 2, float(mesh.alpha2.max()) + spacing / 2)
    ax.set_title("power metric (unit-cost shape changes)")
    return fig


def gait(
    g: Union[Gait, "SimulationResult"],
    over: Optional[GridLike] = None,
    *,
    row: Union[int, str] = "x",
    samples: int = 400,
    title: Optional[str] = None,
) -> Figure:
    """A gait's path ``alpha(t)`` over one period, over the CCF component ``row`` of ``over``.

    Accepts a :class:`geoswim.Gait` or a simulation result (its ``gait``). The path is the
    gait's exact samples at ``samples`` evenly spaced times; the arrow marks the direction of
    travel at t = 0.
    """
    path_gait = g if isinstance(g, Gait) else g.gait
    if path_gait.dim != 2:
        raise ValueError(f"gait draws two shape variables, the gait has {path_gait.dim}")
    if samples < 8:
        raise ValueError(f"samples must be >= 8, got {samples}")
    t = np.linspace(0.0, 1.0, samples)
    alpha, rate = path_gait.sample(t)
    if over is not None:
        fig = ccf(over, row, title=title)
        ax = fig.axes[0]
    else:
        fig, axes = _panels(1, title)
        ax = axes[0]
    ax.plot(alpha[:, 0], alpha[:, 1], color="black", lw=1.5, label="gait")
    ax.annotate(
        "",
        xy=(alpha[0, 0] + 0.05 * rate[0, 0], alpha[0, 1] + 0.05 * rate[0, 1]),
        xytext=(alpha[0, 0], alpha[0, 1]),
        arrowprops={"arrowstyle": "->", "color": "black"},
    )
    return fig


def trajectory(result: "SimulationResult", *, title: Optional[str] = None) -> Figure:
    """The body's path in the plane over the simulated periods: ``(x(t), y(t))`` of the base
    frame and of the minimum-perturbation frame, with the heading θ every tenth of the path."""
    fig = Figure(figsize=(5.5, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.set_aspect("equal")
    for traj, label, style in (
        (np.asarray(result.trajectory), "base frame", "-"),
        (np.asarray(getattr(result, "trajectory_optimal", np.empty((0, 4)))), "optimal coordinates", "--"),
    ):
        if traj.ndim != 2 or traj.shape[0] == 0 or traj.shape[1] < 4:
            continue
        ax.plot(traj[:, 1], traj[:, 2], style, label=label)
        every = max(traj.shape[0] // 10, 1)
        head = traj[::every]
        ax.quiver(head[:, 1], head[:, 2], np.cos(head[:, 3]), np.sin(head[:, 3]), width=0.004)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend()
    ax.set_title(title or f"{result.system}: body trajectory")
    return fig


def write_connection_figures(
    grid: "ConnectionGrid",
    directory: Union[str, "os.PathLike[str]"],
    *,
    ext: str = "png",
    arrows: int = 21,
    title: Optional[str] = None,
) -> List[str]:
    """Writes the CLI's connection figures into ``directory`` (created if missing), by its file
    names — ``connection_{x,y,theta}``, ``ccf_{x,y,theta}``, ``metric`` — and returns the names.
    Each file is written to a temporary name and renamed, so a reader never sees half a figure.
    """
    if ext not in ("png", "svg", "pdf"):
        raise ValueError(f"ext must be png, svg or pdf, got {ext!r}")
    os.makedirs(directory, exist_ok=True)
    names: List[str] = []

    def save(fig: Figure, stem: str) -> None:
        name = f"{stem}.{ext}"
        path = os.path.join(directory, name)
        tmp = os.path.join(directory, f".{name}.tmp")
        fig.savefig(tmp, format=ext, dpi=120)
        os.replace(tmp, path)
        names.append(name)

    for r, row_name in enumerate(ROWS):
        save(connection(grid, r, arrows=arrows, title=title), f"connection_{row_name}")
    for r, row_name in enumerate(ROWS):
        save(ccf(grid, r, title=title), f"ccf_{row_name}")
    save(metric(grid, title=title), "metric")
    return names
