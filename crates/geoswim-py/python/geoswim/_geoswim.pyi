"""Type stub of the native module ``geoswim._geoswim`` (src/lib.rs, src/system.rs, src/gait.rs,
src/optimal.rs, src/simulate.rs, src/optimize.rs, src/sweep.rs, src/logs.rs, src/synth.rs,
src/empirical.rs, src/errors.rs).

Use the public wrappers in ``geoswim``; this module is private. Every array
returned is a new float64 array. Keep in sync with the Rust signatures:
tests/test_system.py and tests/test_stubs.py compare this stub with the
runtime signatures.
"""

from os import PathLike
from typing import Any, Callable, Final, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: Final[str]
PRESETS: Final[tuple[str, ...]]

class GeoswimError(Exception): ...
class ConfigError(GeoswimError): ...
class ShapeError(GeoswimError): ...
class SingularError(GeoswimError): ...
class StretchError(GeoswimError): ...
class LogError(GeoswimError): ...
class RigError(GeoswimError): ...
class DataError(GeoswimError): ...

def _sample_error(kind: str) -> BaseException:
    """The exception mapped from a sample core error (tests only)."""

class System:
    @staticmethod
    def build(source: str, value: str, overrides: dict[str, Any]) -> System: ...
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
        self,
        n: int,
        ranges: Optional[list[tuple[float, float]]] = None,
        progress: Optional[Callable[[int, int], object]] = None,
    ) -> dict[str, npt.NDArray[np.float64]]: ...
    def to_toml(self) -> str: ...
    def __reduce__(self) -> tuple[Callable[..., System], tuple[str, str, dict[str, None]]]: ...
    def __eq__(self, other: object) -> bool: ...

class Gait:
    @staticmethod
    def circle(center: tuple[float, float], radius: float) -> Gait: ...
    @staticmethod
    def ellipse(center: tuple[float, float], axes: tuple[float, float], tilt: float) -> Gait: ...
    @staticmethod
    def fourier(mean: list[float], cos: list[list[float]], sin: list[list[float]]) -> Gait: ...
    @staticmethod
    def polygon(points: list[tuple[float, float]], order: Optional[int] = None) -> Gait: ...
    @staticmethod
    def ellipse_sweep(
        center: tuple[float, float],
        axes: tuple[float, float],
        diagonal_axes: tuple[float, float],
        loops: int,
    ) -> Gait: ...
    @staticmethod
    def lawnmower(lo: tuple[float, float], hi: tuple[float, float], lanes: int) -> Gait: ...
    @property
    def dim(self) -> int: ...
    def sample(
        self, t: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def reversed(self) -> Gait: ...
    def to_fourier(self) -> Gait: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __eq__(self, other: object) -> bool: ...

class OptimalCoordinates:
    def __init__(
        self,
        system: System,
        nodes: int = 31,
        ranges: Optional[list[tuple[float, float]]] = None,
    ) -> None: ...
    @property
    def system(self) -> System: ...
    @property
    def nodes(self) -> int: ...
    @property
    def ranges(self) -> list[tuple[float, float]]: ...
    @property
    def domain(self) -> list[tuple[float, float]]: ...
    @property
    def reference(self) -> tuple[float, float]: ...
    def nodal_beta(self) -> npt.NDArray[np.float64]: ...
    def beta(
        self, alpha: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def connection(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def ccf(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def corrected_bvi(self, gait: Gait) -> npt.NDArray[np.float64]: ...
    def grid(
        self, n: int, ranges: Optional[list[tuple[float, float]]] = None
    ) -> dict[str, npt.NDArray[np.float64]]: ...
    def __reduce__(self) -> tuple[Any, tuple[System, int, list[tuple[float, float]]]]: ...

class OptimalCoordinatesNd:
    def __init__(
        self,
        system: System,
        nodes: int = 31,
        ranges: Optional[list[tuple[float, float]]] = None,
    ) -> None: ...
    @property
    def system(self) -> System: ...
    @property
    def nodes(self) -> int: ...
    @property
    def ranges(self) -> list[tuple[float, float]]: ...
    @property
    def domain(self) -> list[tuple[float, float]]: ...
    @property
    def reference(self) -> list[float]: ...
    def nodal_beta(self) -> npt.NDArray[np.float64]: ...
    def beta(
        self, alpha: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def connection(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def ccf(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def __reduce__(self) -> tuple[Any, tuple[System, int, list[tuple[float, float]]]]: ...

def coords_nodes_nd(requested: int, m: int) -> int: ...
def simulate_nd(
    gait: Gait,
    coords: OptimalCoordinatesNd,
    *,
    periods: int,
    tolerance: float,
    min_steps: int,
    max_steps: int,
    trajectory_samples: int,
) -> dict[str, Any]: ...
def connection_grid_nd(
    system: System,
    n: int,
    ranges: list[tuple[float, float]],
    pair: Optional[tuple[int, int]] = None,
    fixed: Optional[list[tuple[int, float]]] = None,
    coords: Optional[OptimalCoordinatesNd] = None,
) -> dict[str, npt.NDArray[np.float64]]: ...

def simulate(
    system: Union[System, EmpiricalField],
    gait: Gait,
    coords: Optional[OptimalCoordinates] = None,
    *,
    periods: int,
    tolerance: float,
    min_steps: int,
    max_steps: int,
    trajectory_samples: int,
) -> dict[str, Any]: ...
def optimize(
    coords: OptimalCoordinates,
    objective: str,
    direction: str,
    *,
    seed: Optional[Gait] = None,
    order: Optional[int] = None,
    max_iterations: Optional[int] = None,
    gradient_tolerance: Optional[float] = None,
    initial_radius: Optional[float] = None,
    min_radius: Optional[float] = None,
    panels: Optional[int] = None,
    amplitude_fraction: Optional[float] = None,
    hessian: Optional[str] = None,
    cost_budget: Optional[float] = None,
    unconstrained: bool = False,
    simulation_tolerance: Optional[float] = None,
    support: Optional[str] = None,
) -> dict[str, Any]: ...
def optimize_body(
    system: System,
    objective: str,
    direction: str,
    *,
    seed: Optional[Gait] = None,
    range: Optional[list[tuple[float, float]]] = None,
    order: Optional[int] = None,
    max_iterations: Optional[int] = None,
    gradient_tolerance: Optional[float] = None,
    initial_radius: Optional[float] = None,
    panels: Optional[int] = None,
    amplitude_fraction: Optional[float] = None,
    cost_budget: Optional[float] = None,
    simulation_tolerance: Optional[float] = None,
) -> dict[str, Any]: ...
def sweep(config: dict[str, Any]) -> str: ...
def sweep_config_default() -> dict[str, Any]: ...
def sweep_config_from_toml(text: str) -> dict[str, Any]: ...
def sweep_config_validate(config: dict[str, Any]) -> dict[str, Any]: ...
def sweep_b_values(config: dict[str, Any], kind: str) -> list[float]: ...
def rms_length(system: System, gait: Gait) -> float: ...

def read_log(path: str) -> dict[str, Any]: ...
def read_recording(
    path: str, format: Optional[str] = None, units: Optional[str] = None, lenient: bool = False
) -> dict[str, Any]: ...
def write_log(
    path: str,
    markers: dict[str, Any],
    rig: Optional[dict[str, Any]] = None,
    compression: str = "zstd",
    metadata: Optional[dict[str, str]] = None,
) -> None: ...
def convert(
    input: str,
    output: str,
    format: Optional[str] = None,
    units: Optional[str] = None,
    up: str = "auto",
    rig: Optional[dict[str, Any]] = None,
    rig_path: Optional[str] = None,
    compression: str = "zstd",
    lenient: bool = False,
) -> str: ...
def rig_validate(d: dict[str, Any]) -> dict[str, Any]: ...
def rig_from_toml(path: str) -> dict[str, Any]: ...
def rig_piecewise_default(n: int, body_length_m: float) -> dict[str, Any]: ...
def rig_metadata(d: dict[str, Any]) -> dict[str, str]: ...
def synth(
    system: System,
    gait: Gait,
    *,
    rig: Optional[dict[str, Any]] = None,
    body_length: float = 0.22,
    period: float = 1.0,
    periods: float = 4.0,
    rate: float = 120.0,
    noise_mm: float = 0.0,
    dropout_rate: float = 0.0,
    dropout_frames: float = 3.0,
    jitter_ms: float = 0.0,
    up: str = "z",
    seed: int = 1,
    out: Optional[str] = None,
) -> dict[str, Any]: ...
def load_trial(
    source: Union[str, dict[str, Any]],
    rig: Optional[dict[str, Any]] = None,
    base_frame: Optional[str] = None,
    lenient: bool = False,
) -> dict[str, Any]: ...

class EmpiricalField:
    @staticmethod
    def from_parts(
        alpha1: list[float],
        alpha2: list[float],
        supported: list[bool],
        basis: list[float],
        coef: list[float],
        cov: list[float],
        residual_rms: list[float],
        metric: Optional[System] = None,
    ) -> EmpiricalField: ...
    @property
    def name(self) -> str: ...
    @property
    def metric_system(self) -> Optional[System]: ...
    @property
    def support(self) -> str: ...
    @property
    def supported_rectangle(self) -> Optional[list[tuple[float, float]]]: ...
    def inside(self, alpha: npt.ArrayLike) -> bool: ...
    def connection(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def metric(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def value(self, alpha: npt.ArrayLike) -> dict[str, npt.NDArray[np.float64]]: ...
    def optimal_coordinates(
        self, nodes: int = 31, ranges: Optional[list[tuple[float, float]]] = None
    ) -> OptimalCoordinates: ...

def empirical_optimal(
    field: EmpiricalField,
    *,
    fe_nodes: int = 21,
    draws: int = 48,
    seed: int = 13,
    ranges: Optional[list[tuple[float, float]]] = None,
) -> dict[str, Any]: ...
def empirical_holdout(
    field: EmpiricalField,
    source: Union[str, dict[str, Any]],
    *,
    rig: Optional[dict[str, Any]] = None,
    base_frame: Optional[str] = None,
    lenient: bool = False,
    draws: int = 200,
    seed: int = 14,
) -> dict[str, Any]: ...

class EmpiricalConnection:
    def arrays(self) -> dict[str, Any]: ...
    @staticmethod
    def from_arrays(d: dict[str, Any]) -> EmpiricalConnection: ...
    def predict(
        self, alpha: npt.ArrayLike, alpha_dot: npt.ArrayLike
    ) -> npt.NDArray[np.float64]: ...
    def connection_at(self, alpha: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]: ...

def empirical(
    sources: list[Union[str, dict[str, Any]]],
    *,
    grid: int = 21,
    range: Optional[list[tuple[float, float]]] = None,
    rcond: float = 0.7,
    k_min: int = 6,
    max_radius: Optional[float] = None,
    method: str = "knn",
    rig: Optional[dict[str, Any]] = None,
    base_frame: Optional[str] = None,
    lenient: bool = False,
    system: Optional[System] = None,
) -> tuple[dict[str, Any], list[dict[str, Any]]]: ...

class Diagnosis:
    def json(self) -> str: ...
    def estimates(
        self,
    ) -> list[
        tuple[
            str,
            float,
            tuple[float, float],
            float,
            str,
            bool,
            list[float],
            Optional[tuple[float, float]],
            Optional[tuple[float, float]],
            Optional[float],
        ]
    ]: ...
    def elongation_kind(self) -> Optional[str]: ...
    def write_report(self, dir: str) -> None: ...

def diagnose(
    system: System,
    sources: list[Union[str, dict[str, Any]]],
    *,
    rig: Optional[dict[str, Any]] = None,
    bootstrap: int = 2,
    max_effects: int = 2,
    seed: int = 1,
    lenient: bool = False,
) -> Diagnosis: ...
