"""Small typed result objects shared by simulate, optimize and the sweep."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping

import numpy as np

from ._system import FloatArray

__all__ = ["Efficiency"]

_COMPONENTS = ("x", "y", "theta")


@dataclass(frozen=True, eq=False)
class Efficiency(Mapping[str, float]):
    """Displacement per unit metric cost, per component of (x, y, theta):
    ``efficiency = displacement_optimal / cost``.

    A read-only mapping ``{"x": Ex, "y": Ey, "theta": Eth}`` (so
    ``r.efficiency["x"]``, ``dict(r.efficiency)`` and comparison with a dict
    work) that also has attributes ``.x``, ``.y``, ``.theta``.
    """

    x: float
    y: float
    theta: float

    @classmethod
    def _from_array(cls, a: FloatArray) -> Efficiency:
        return cls(float(a[0]), float(a[1]), float(a[2]))

    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> Efficiency:
        """From the JSON object ``{"x": .., "y": .., "theta": ..}``."""
        return cls(float(d["x"]), float(d["y"]), float(d["theta"]))

    def __getitem__(self, key: str) -> float:
        if key not in _COMPONENTS:
            raise KeyError(key)
        return float(getattr(self, key))

    def __iter__(self) -> Iterator[str]:
        return iter(_COMPONENTS)

    def __len__(self) -> int:
        return 3

    def as_array(self) -> FloatArray:
        """(3,) array (x, y, theta)."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)

    def to_dict(self) -> Dict[str, float]:
        """``{"x": Ex, "y": Ey, "theta": Eth}`` (the CLI's JSON object)."""
        return {"x": self.x, "y": self.y, "theta": self.theta}


def _floats(a: Any) -> List[float]:
    """A 1-D array as a list of Python floats (exact)."""
    return [float(v) for v in np.asarray(a, dtype=np.float64).reshape(-1)]


def _pairs(ranges: Any) -> List[List[float]]:
    return [[float(lo), float(hi)] for lo, hi in ranges]


def _array(values: Any) -> FloatArray:
    """A JSON list of numbers as a float64 array (exact: JSON floats round-trip)."""
    return np.array(values, dtype=np.float64)


def _report(text: str) -> Dict[str, Any]:
    """The native module's serialisation of a typed result (the CLI's ``--json`` object)."""
    report = json.loads(text)
    if not isinstance(report, dict):
        raise TypeError(f"a native report must be a JSON object, got {type(report).__name__}")
    return report
