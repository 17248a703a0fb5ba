"""optimize: Python == CLI bit for bit, the result object, errors."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import geoswim
from conftest import CliRunner


@pytest.fixture(scope="module")
def purcell() -> geoswim.System:
    return geoswim.System.preset("purcell")


@pytest.fixture(scope="module")
def result(purcell: geoswim.System) -> geoswim.OptimalGaitResult:
    return geoswim.optimize(purcell, coords_nodes=11, order=2)


def test_python_equals_cli_bit_for_bit(geoswim_cli: CliRunner, result: geoswim.OptimalGaitResult) -> None:
    cli = geoswim_cli("optimize", "--system", "purcell", "--coords-nodes", "11", "--order", "2", "--json")
    assert result.to_dict() == cli


def test_displacement_objective_with_a_seed_equals_cli(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    seed = geoswim.Gait.ellipse((1.0, 0.5), center=(0.1, 0.0), tilt=0.25)
    f = tmp_path / "seed.toml"
    f.write_text('version = 1\n[gait]\ntype = "ellipse"\ncenter = [0.1, 0.0]\naxes = [1.0, 0.5]\ntilt = 0.25\n')
    cli = geoswim_cli(
        "optimize", "--system", "serpenoid", "--objective", "displacement", "--direction", "theta",
        "--coords-nodes", "9", "--order", "1", "--max-iterations", "20", "--seed", str(f), "--json",
    )
    r = geoswim.optimize(
        geoswim.System.preset("serpenoid"), "displacement", "theta",
        seed=seed, coords_nodes=9, order=1, max_iterations=20,
    )
    assert r.to_dict() == cli


def test_unconstrained_displacement_equals_cli_and_beats_the_efficient_gait(
    geoswim_cli: CliRunner, purcell: geoswim.System
) -> None:
    coords = geoswim.OptimalCoordinates(purcell, nodes=15)
    free = geoswim.optimize(purcell, "displacement", unconstrained=True, coords=coords)
    efficient = geoswim.optimize(purcell, "efficiency", coords=coords)
    cli = geoswim_cli(
        "optimize", "--system", "purcell", "--objective", "displacement", "--unconstrained",
        "--coords-nodes", "15", "--json",
    )
    assert free.to_dict() == cli
    assert free.unconstrained and free.cost_budget is None and not efficient.unconstrained
    assert free.converged and efficient.converged
    # farther than the efficient gait, in the same sense, at a higher cost and lower
    # efficiency (thesis fig. 2.4; measured -0.1031 vs -0.0814, cost 1.157 vs 0.733)
    dx, ex = free.displacement_optimal[0], efficient.displacement_optimal[0]
    assert dx * ex > 0 and abs(dx) > 1.2 * abs(ex)
    assert free.cost > 1.4 * efficient.cost
    assert abs(free.efficiency["x"]) < 0.9 * abs(efficient.efficiency["x"])
    # near the zero contour of DA_opt,x (to the 15-node spline the optimiser sees: measured
    # 25 % of the field at the centre of the loop), while the efficient gait cuts through
    # the well (measured 100 %)
    ts = np.linspace(0.0, 1.0, 64, endpoint=False)

    def largest_ccf(r: geoswim.OptimalGaitResult) -> float:
        alpha, _ = r.gait.sample(ts)
        return max(abs(float(coords.ccf(a)[0])) for a in alpha)

    centre = abs(float(coords.ccf((0.0, 0.0))[0]))
    assert largest_ccf(free) < 0.35 * centre < 0.5 * largest_ccf(efficient)
    with pytest.raises(ValueError, match="exclude each other"):
        geoswim.optimize(purcell, "displacement", unconstrained=True, cost_budget=1.0, coords=coords)


def test_result_object(result: geoswim.OptimalGaitResult) -> None:
    assert result.objective == "efficiency" and result.direction == "x"
    assert result.status in ("converged", "stalled", "iteration-limit")
    assert result.converged == (result.status == "converged")
    assert result.gait.kind == "fourier" and len(result.gait.to_dict()["cos"][0]) == 2
    assert result.displacement_optimal.shape == (3,) and result.surrogate_cbvi.shape == (3,)
    assert np.array_equal(result.efficiency.as_array(), result.displacement_optimal / result.cost)
    assert result.objective_value == result.efficiency["x"]
    assert result.history.ndim == 1 and result.history.size >= 1
    assert result.sense in (1.0, -1.0) and result.cost_budget is None and not result.unconstrained
    # the optimum beats its seed's surrogate (the optimiser maximises sense * J)
    assert result.sense * result.surrogate_objective >= result.sense * result.history[0]
    assert json.loads(json.dumps(result.to_dict())) == result.to_dict()
    copy = pickle.loads(pickle.dumps(result))
    assert copy.to_dict() == result.to_dict()


def test_optimal_gait_simulates_to_the_reported_numbers(
    purcell: geoswim.System, result: geoswim.OptimalGaitResult
) -> None:
    r = geoswim.simulate(purcell, result.gait, tolerance=1e-8, coords=result.coords)
    assert np.allclose(r.displacement_optimal, result.displacement_optimal, atol=1e-7)
    assert r.cost == pytest.approx(result.cost, abs=1e-7)


def test_errors(purcell: geoswim.System) -> None:
    coords = geoswim.OptimalCoordinates(purcell, nodes=5)
    with pytest.raises(geoswim.ConfigError, match="unknown objective 'speed'"):
        geoswim.optimize(purcell, "speed", coords=coords)
    with pytest.raises(geoswim.ConfigError, match="unknown direction 'z'"):
        geoswim.optimize(purcell, "efficiency", "z", coords=coords)
    with pytest.raises(ValueError, match="hessian"):
        geoswim.optimize(purcell, coords=coords, hessian="newton")
    with pytest.raises(geoswim.ConfigError, match="order"):
        geoswim.optimize(purcell, coords=coords, order=0)
    with pytest.raises(geoswim.ConfigError, match="more than the optimiser's order"):
        geoswim.optimize(purcell, coords=coords, order=1, seed=geoswim.Gait.fourier([0, 0], [[0, 1], [0]], [[0], [1]]))
    with pytest.raises(TypeError):
        geoswim.optimize(purcell, coords=coords, seed="circle")  # type: ignore[arg-type]
