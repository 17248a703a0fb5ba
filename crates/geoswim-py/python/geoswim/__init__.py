"""geoswim: geometric mechanics of drag-dominated swimmers.

The local connection A(alpha), power metric M(alpha) and constraint curvature
DA(alpha) of resistive-force swimmers, computed by the Rust crate geoswim-core.

Convention: the body velocity is ``xi = (x, y, theta) = -A(alpha) alpha_dot``.

>>> import geoswim
>>> s = geoswim.System.preset("purcell")
>>> s.connection([0.0, 0.0]).shape
(3, 2)

Errors derive from :class:`GeoswimError`: :class:`ConfigError` (unknown
preset, invalid parameter, bad system file), :class:`ShapeError` (wrong
length, NaN/inf), :class:`SingularError` (singular Pfaffian drag block),
:class:`StretchError` (non-positive stretch, outside a tabulated curve).
Unreadable files raise FileNotFoundError / PermissionError / OSError.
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
from ._system import ConnectionGrid, System

__all__ = [
    "PRESETS",
    "ConfigError",
    "ConnectionGrid",
    "GeoswimError",
    "ShapeError",
    "SingularError",
    "StretchError",
    "System",
    "__version__",
]
