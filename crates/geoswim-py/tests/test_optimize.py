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


def test_result_object(result: geoswim.OptimalGaitResult) -> None:
    assert result.objective == "efficiency" and result.direction == "x"
    assert result.status in ("converged", "stalled", "iteration-limit")
    assert result.converged == (result.status == "converged")
    assert result.gait.kind == "fourier" and len(result.gait.to_dict()["cos"][0]) == 2
    assert result.displacement_optimal.shape == (3,) and result.surrogate_cbvi.shape == (3,)
    assert np.array_equal(result.efficiency.as_array(), result.displacement_optimal / result.cost)
    assert result.objective_value == result.efficiency["x"]
    assert result.history.ndim == 1 and result.history.size >= 1
    assert result.sense in (1.0, -1.0) and result.cost_budget is None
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
