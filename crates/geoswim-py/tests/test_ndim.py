"""Shape spaces of m != 2 dimensions from Python (issue 18): the four-link chain of
examples/systems/ simulates in its base frame and optimises there, and ``to_dict()`` is the
CLI's JSON, key for key and float for float."""

from __future__ import annotations

import math

import numpy as np
import pytest

import geoswim
from conftest import REPO, CliRunner

FOUR_LINK = REPO / "examples" / "systems" / "four_link.toml"
GAIT_FILE = REPO / "examples" / "systems" / "four_link_gait.toml"


@pytest.fixture(scope="module")
def four_link() -> geoswim.System:
    return geoswim.System.from_toml(FOUR_LINK)


def gait() -> geoswim.Gait:
    return geoswim.Gait.fourier(
        [0.0, 0.0, 0.0],
        [[0.8, 0.0], [0.0, 0.1], [-0.8, 0.0]],
        [[0.0, 0.1], [0.8, 0.0], [0.0, 0.0]],
    )


def test_four_link_simulates_in_the_base_frame(four_link: geoswim.System) -> None:
    assert four_link.n_shapes == 3
    r = geoswim.simulate_body(four_link, gait())
    assert r.displacement.shape == (3,) and r.converged and r.shape_variables == 3
    assert "has 3" in r.optimal_note
    assert math.isclose(r.efficiency["x"], float(r.displacement[0]) / r.cost, rel_tol=1e-15)
    d = r.to_dict()
    assert d["displacement_optimal"] is None and d["optimal"] is None and d["efficiency_frame"] == "body"
    with pytest.raises(ValueError, match="simulate_body"):
        geoswim.simulate(four_link, gait())
    # for m = 2 the base-frame numbers are simulate's
    purcell = geoswim.System.preset("purcell")
    circle = geoswim.Gait.circle(radius=1.0, center=(0.0, 0.0))
    both, body = geoswim.simulate(purcell, circle), geoswim.simulate_body(purcell, circle)
    assert np.array_equal(both.displacement, body.displacement) and both.cost == body.cost


def test_four_link_simulation_equals_cli(geoswim_cli: CliRunner, four_link: geoswim.System) -> None:
    cli = geoswim_cli("simulate", "--system", str(FOUR_LINK), "--gait", str(GAIT_FILE), "--json")
    assert geoswim.simulate_body(four_link, gait()).to_dict() == cli


def test_four_link_optimises_in_the_base_frame(geoswim_cli: CliRunner, four_link: geoswim.System) -> None:
    r = geoswim.optimize_body(four_link, "efficiency", "x", order=1, coords_range=(-3.0, 3.0))
    assert r.converged and r.frame == "body" and not r.bound_active
    assert abs(r.objective_value) > abs(float(r.history[0])) + 1e-3 and r.sense * r.objective_value > 0
    np.testing.assert_allclose(r.objective_value, r.objective_fixed_steps, rtol=1e-6)
    cli = geoswim_cli(
        "optimize", "--system", str(FOUR_LINK), "--coords-range=-3,3", "--order", "1", "--json"
    )
    assert r.to_dict() == cli
    with pytest.raises(ValueError, match="optimize_body"):
        geoswim.optimize(four_link, "efficiency", "x")
