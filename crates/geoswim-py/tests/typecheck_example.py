"""A tiny typed use of the public API, checked by ``mypy --strict`` (scripts/test-python)
and run as a smoke test. Not a pytest module (its name does not start with ``test_``)."""

from __future__ import annotations

from typing import List, Tuple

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
    gait: geoswim.Gait = geoswim.Gait.circle(radius=1.0, center=(0.0, 0.0))
    alpha, alpha_dot = gait.sample(np.linspace(0.0, 1.0, 5))
    coords = geoswim.OptimalCoordinates(geoswim.System.preset("purcell"), nodes=7)
    r: geoswim.SimulationResult = geoswim.simulate(geoswim.System.preset("purcell"), gait, coords=coords)
    eff_x: float = r.efficiency["x"]
    beta: npt.NDArray[np.float64] = coords.beta([0.1, 0.2])
    best: geoswim.OptimalGaitResult = geoswim.optimize(coords.system, "efficiency", "x", order=1, coords=coords)
    config = geoswim.SweepConfig(systems=("piecewise",), elongations=("quadratic",), steps=1, coords_nodes=5, order=1)
    chains: List[geoswim.SweepConfig] = config.chains()
    assert alpha.shape == (5, 2) and alpha_dot.shape == (5, 2) and r.trajectory.shape[1] == 4
    assert beta.shape == (3,) and isinstance(eff_x, float) and best.gait.kind == "fourier" and len(chains) == 1
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "synth.mcap"
        rec: geoswim.SynthResult = geoswim.synth(
            geoswim.System.preset("piecewise"),
            geoswim.Gait.lawnmower((-3.0, -3.0), (3.0, 3.0), 5),
            period=10.0, periods=1.0, noise_mm=0.1, out=log_path,
        )
        log: geoswim.Log = geoswim.read_log(log_path)
        assert log.markers is not None and log.rig is not None
        positions: npt.NDArray[np.float64] = log.markers.positions
        rig: geoswim.Rig = geoswim.Rig.from_dict(log.rig.to_dict())
        trial: geoswim.Trial = geoswim.load_trial(log_path, rig=rig)
        emp: geoswim.EmpiricalResult = geoswim.empirical([log], grid=7)
        xi_hat: npt.NDArray[np.float64] = emp.predict([0.0, 0.0], [1.0, 0.0])
        assert positions.shape == rec.markers.positions.shape and trial.alpha.shape[1] == 2
        assert emp.A.shape == (7, 7, 3, 2) and xi_hat.shape == (3,)
    print(f"typed example ok: {s!r}, xi = {xi}")


if __name__ == "__main__":
    main()
