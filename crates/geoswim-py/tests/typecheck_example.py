"""A tiny typed use of the public API, checked by ``mypy --strict`` (scripts/test-python)
and run as a smoke test. Not a pytest module (its name does not start with ``test_``)."""

from __future__ import annotations

from typing import Tuple

import numpy as np
import numpy.typing as npt

import geoswim


def body_velocity(system: geoswim.System, alpha: npt.ArrayLike, alpha_dot: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """xi = -A(alpha) alpha_dot."""
    a: npt.NDArray[np.float64] = system.connection(alpha)
    return -a @ np.asarray(alpha_dot, dtype=np.float64)


def main() -> None:
    s: geoswim.System = geoswim.System.preset("piecewise", elongation="quadratic:0.05", drag_ratio=2.0)
    m: int = s.n_shapes
    window: Tuple[Tuple[float, float], ...] = s.default_range
    xi = body_velocity(s, [1.0, 0.5], [0.0, 1.0])
    metric: npt.NDArray[np.float64] = s.metric([1.0, 0.5])
    ccf: npt.NDArray[np.float64] = s.ccf((1.0, 0.5))
    length: float = s.total_length(np.array([1, 0]))
    grid: geoswim.ConnectionGrid = s.connection_grid(5, range=(-1.0, 1.0))
    text: str = s.to_toml()
    try:
        geoswim.System.preset("no-such-swimmer")
    except geoswim.ConfigError as err:
        message: str = str(err)
    assert m == 2 and len(window) == 2 and xi.shape == (3,) and metric.shape == (2, 2)
    assert ccf.shape == (3,) and length > 1.0 and grid.A.shape == (5, 5, 3, 2)
    assert "version = 1" in text and "no-such-swimmer" in message
    print(f"typed example ok: {s!r}, xi = {xi}")


if __name__ == "__main__":
    main()
