"""Type stub of the native module ``geoswim._geoswim`` (src/lib.rs, src/system.rs, src/errors.rs).

Use the public wrappers in ``geoswim``; this module is private. Every array
returned is a new float64 array. Keep in sync with the Rust signatures:
tests/test_system.py compares this stub with the runtime signatures.
"""

from os import PathLike
from typing import Callable, Final, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: Final[str]
PRESETS: Final[tuple[str, ...]]

class GeoswimError(Exception): ...
class ConfigError(GeoswimError): ...
class ShapeError(GeoswimError): ...
class SingularError(GeoswimError): ...
class StretchError(GeoswimError): ...

def _sample_error(kind: str) -> BaseException:
    """The exception mapped from a sample core error (tests only)."""

class System:
    @staticmethod
    def preset(
        name: str,
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
    ) -> System: ...
    @staticmethod
    def from_toml(
        path: Union[str, PathLike[str]],
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
    ) -> System: ...
    @staticmethod
    def from_toml_string(
        text: str,
        *,
        elongation: Optional[str] = None,
        drag_ratio: Optional[float] = None,
        drag_coefficient: Optional[float] = None,
        base_frame: Optional[str] = None,
        length: Optional[float] = None,
    ) -> System: ...
    @property
    def name(self) -> str: ...
    @property
    def n_shapes(self) -> int: ...
    @property
    def default_range(self) -> list[tuple[float, float]]: ...
    def connection(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def metric(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def ccf(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def total_length(self, alpha: npt.ArrayLike) -> float: ...
    def connection_grid(
        self, n: int, ranges: Optional[list[tuple[float, float]]] = None
    ) -> dict[str, npt.NDArray[np.float64]]: ...
    def to_toml(self) -> str: ...
    def __reduce__(self) -> tuple[Callable[[str], System], tuple[str]]: ...
    def __eq__(self, other: object) -> bool: ...
