"""geoswim: geometric mechanics of drag-dominated swimmers.

The local connection A(alpha), power metric M(alpha) and constraint curvature
DA(alpha) of resistive-force swimmers, their minimum-perturbation coordinates,
gaits, simulation, gait optimisation and the extensibility sweep, computed by
the Rust crate geoswim-core.

Convention: the body velocity is ``xi = (x, y, theta) = -A(alpha) alpha_dot``.

>>> import geoswim
>>> s = geoswim.System.preset("purcell")
>>> s.connection([0.0, 0.0]).shape
(3, 2)
>>> r = geoswim.simulate(s, geoswim.Gait.circle(radius=1.0))
>>> r.displacement.shape, r.trajectory.shape[1]
((3,), 4)

Errors derive from :class:`GeoswimError`: :class:`ConfigError` (unknown
preset, invalid parameter, bad system or sweep file, unknown objective or
direction), :class:`ShapeError` (wrong length, NaN/inf, outside the optimal
coordinates' domain), :class:`SingularError` (singular Pfaffian drag block),
:class:`StretchError` (non-positive stretch, outside a tabulated curve).
Unreadable files raise FileNotFoundError / PermissionError / OSError; bad
array arguments raise ValueError.
"""

from ._geoswim import (
    PRESETS,
    ConfigError,
    GeoswimError,
    ShapeError,
    SingularError,
    StretchError,
    __version__,
)
from ._gait import Gait
from ._optimal import OptimalCoordinates, OptimalCoordinatesGrid
from ._optimize import DIRECTIONS, OBJECTIVES, OptimalGaitResult, optimize
from ._results import Efficiency
from ._simulate import SimulationResult, simulate
from ._sweep import SweepConfig, SweepOptimum, SweepRow, SweepTable, rms_length, sweep
from ._system import ConnectionGrid, System

__all__ = [
    "DIRECTIONS",
    "OBJECTIVES",
    "PRESETS",
    "ConfigError",
    "ConnectionGrid",
    "Efficiency",
    "Gait",
    "GeoswimError",
    "OptimalCoordinates",
    "OptimalCoordinatesGrid",
    "OptimalGaitResult",
    "ShapeError",
    "SimulationResult",
    "SingularError",
    "StretchError",
    "SweepConfig",
    "SweepOptimum",
    "SweepRow",
    "SweepTable",
    "System",
    "__version__",
    "optimize",
    "rms_length",
    "simulate",
    "sweep",
]
