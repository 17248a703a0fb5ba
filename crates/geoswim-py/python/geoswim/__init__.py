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
:class:`StretchError` (non-positive stretch, outside a tabulated curve),
:class:`LogError` (a recording that breaks its format, naming the line or
byte; an undecodable schema; nothing usable), :class:`RigError` (an
incomplete or inconsistent marker rig), :class:`DataError` (measured data
that cannot give a result).
Unreadable files raise FileNotFoundError / PermissionError / OSError; bad
array arguments raise ValueError.
"""

from ._geoswim import (
    PRESETS,
    ConfigError,
    DataError,
    GeoswimError,
    LogError,
    RigError,
    ShapeError,
    SingularError,
    StretchError,
    __version__,
)
from ._diagnose import Diagnosis, ParameterEstimate, diagnose
from ._empirical import EmpiricalResult, EmpiricalResultNd, Trial, empirical, load_trial
from ._empirical_system import EmpiricalSystem
from ._gait import Gait
from ._logs import (
    Actuator,
    Log,
    Markers,
    PoseTrack,
    Rig,
    States,
    convert,
    read_log,
    read_recording,
    write_log,
)
from ._optimal import OptimalCoordinates, OptimalCoordinatesGrid
from ._optimize import DIRECTIONS, OBJECTIVES, BodyOptimalGaitResult, OptimalGaitResult, optimize, optimize_body
from ._results import Efficiency
from ._simulate import BodySimulationResult, SimulationResult, SimulationResultNd, simulate, simulate_body
from ._sweep import SweepConfig, SweepOptimum, SweepRow, SweepTable, rms_length, sweep
from ._synth import SynthResult, synth
from ._system import ConnectionGrid, ConnectionGridNd, System

__all__ = [
    "DIRECTIONS",
    "OBJECTIVES",
    "PRESETS",
    "Actuator",
    "BodyOptimalGaitResult",
    "BodySimulationResult",
    "ConfigError",
    "ConnectionGrid",
    "ConnectionGridNd",
    "DataError",
    "Efficiency",
    "EmpiricalResult",
    "EmpiricalResultNd",
    "EmpiricalSystem",
    "Gait",
    "GeoswimError",
    "Log",
    "LogError",
    "Markers",
    "OptimalCoordinates",
    "OptimalCoordinatesGrid",
    "OptimalGaitResult",
    "PoseTrack",
    "Rig",
    "RigError",
    "ShapeError",
    "SimulationResult",
    "SimulationResultNd",
    "SingularError",
    "States",
    "StretchError",
    "SweepConfig",
    "SweepOptimum",
    "SweepRow",
    "SweepTable",
    "Diagnosis",
    "ParameterEstimate",
    "SynthResult",
    "System",
    "Trial",
    "__version__",
    "convert",
    "diagnose",
    "empirical",
    "load_trial",
    "optimize",
    "optimize_body",
    "read_log",
    "read_recording",
    "rms_length",
    "simulate",
    "simulate_body",
    "sweep",
    "synth",
    "write_log",
]
