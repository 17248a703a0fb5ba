"""Shape spaces of m != 2 dimensions from Python (issue 18): the four-link chain of
examples/systems/ simulates in its base frame and optimises there, and ``to_dict()`` is the
CLI's JSON, key for key and float for float."""

from __future__ import annotations

import math
import pathlib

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
    # simulate: the same base frame, and the displacement in the m-D optimal coordinates
    full = geoswim.simulate(four_link, gait())
    assert isinstance(full, geoswim.SimulationResultNd) and full.shape_variables == 3
    assert np.array_equal(full.displacement, r.displacement) and full.cost == r.cost
    assert np.all(np.isfinite(full.displacement_optimal)) and np.all(np.isnan(full.cbvi))
    assert full.coords.nodes == 31 and full.trajectory_optimal.shape == full.trajectory.shape
    np.testing.assert_allclose(full.trajectory_optimal[-1, 1:], full.displacement_optimal, atol=1e-12)
    # for m = 2 the base-frame numbers are simulate's
    purcell = geoswim.System.preset("purcell")
    circle = geoswim.Gait.circle(radius=1.0, center=(0.0, 0.0))
    both, body = geoswim.simulate(purcell, circle), geoswim.simulate_body(purcell, circle)
    assert np.array_equal(both.displacement, body.displacement) and both.cost == body.cost


def test_four_link_simulation_equals_cli(geoswim_cli: CliRunner, four_link: geoswim.System) -> None:
    cli = geoswim_cli("simulate", "--system", str(FOUR_LINK), "--gait", str(GAIT_FILE), "--json")
    assert geoswim.simulate(four_link, gait()).to_dict() == cli
    # simulate_body: the base-frame keys of the same JSON, the optimal-coordinate keys null
    body = geoswim.simulate_body(four_link, gait()).to_dict()
    for key in ("displacement_optimal", "coords"):
        assert body[key] is None and cli[key] is not None
    differ = {"displacement_optimal", "coords", "optimal_note"}
    assert {k: v for k, v in body.items() if k not in differ} == {
        k: v for k, v in cli.items() if k not in differ
    }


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


COORDS = ("--coords-nodes", "9", "--coords-range=-2,2")


def test_optimal_coordinates_in_three_dimensions_equal_cli(
    geoswim_cli: CliRunner, four_link: geoswim.System, tmp_path: pathlib.Path
) -> None:
    oc = geoswim.OptimalCoordinates(four_link, nodes=9, range=(-2.0, 2.0))
    assert oc.n_shapes == 3 and oc.nodal_beta().shape == (9, 9, 9, 3) and oc.reference == (0.0, 0.0, 0.0)
    at = [0.25, -0.25, 0.75]
    cli = geoswim_cli(
        "connection", "--system", str(FOUR_LINK), "--at=0.25,-0.25,0.75", "--coords", "optimal",
        "--json", *COORDS,
    )
    assert oc.connection(at).tolist() == cli["local_connection"]
    assert oc.ccf(at).tolist() == cli["ccf"]
    # DA_opt = Ad_{beta^-1} DA, pair by pair (the core's exact DA; independent rotation here)
    x, y, th = oc.beta(at)
    c, s = math.cos(th), math.sin(th)
    ad_inv = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, -y], [0.0, 1.0, x], [0.0, 0.0, 1.0]]
    )
    np.testing.assert_allclose(oc.ccf(at), four_link.ccf(at) @ ad_inv.T, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="has 3"):
        oc.corrected_bvi(gait())
    # simulate on given coordinates == the CLI with the same coordinates
    loop = geoswim.Gait.fourier([0.25, -0.25, 0.75], [[0.05], [0.0], [0.0]], [[0.0], [0.0], [0.05]])
    r = geoswim.simulate(four_link, loop, coords=oc)
    gait_file = tmp_path / "loop.toml"
    gait_file.write_text(
        "version = 1\n[gait]\ntype = 'fourier'\nmean = [0.25, -0.25, 0.75]\n"
        "cos = [[0.05], [0.0], [0.0]]\nsin = [[0.0], [0.0], [0.05]]\n"
    )
    cli_sim = geoswim_cli(
        "simulate", "--system", str(FOUR_LINK), "--gait", str(gait_file), "--json", *COORDS
    )
    assert r.to_dict() == cli_sim


def test_connection_grid_in_three_dimensions_equals_cli(
    geoswim_cli: CliRunner, four_link: geoswim.System, tmp_path: pathlib.Path
) -> None:
    g = four_link.connection_grid(5, range=(-1.0, 1.0))
    assert isinstance(g, geoswim.ConnectionGridNd) and g.A.shape == (5, 5, 5, 3, 3)
    geoswim_cli(
        "connection", "--system", str(FOUR_LINK), "--grid", "5", "--range=-1,1", "--plots", "none",
        "--json", "--out", str(tmp_path / "full"),
    )
    with np.load(tmp_path / "full" / "connection.npz") as npz:
        for key, value in g.to_dict().items():
            assert np.array_equal(npz[key], value), key
    # a slice in optimal coordinates: slice=(1, 2), at_fixed={0: 0.5} is --slice 2,3 --at-fixed a1=0.5
    oc = geoswim.OptimalCoordinates(four_link, nodes=9, range=(-2.0, 2.0))
    s = four_link.connection_grid(5, range=(-1.0, 1.0), slice=(1, 2), at_fixed={0: 0.5}, coords=oc)
    assert s.A.shape == (5, 5, 3, 3) and s.coords == "optimal" and s.fixed[0] == 0.5
    geoswim_cli(
        "ccf", "--system", str(FOUR_LINK), "--grid", "5", "--range=-1,1", "--slice", "2,3",
        "--at-fixed", "a1=0.5", "--coords", "optimal", "--plots", "none", "--json",
        "--out", str(tmp_path / "slice"), *COORDS,
    )
    with np.load(tmp_path / "slice" / "connection.npz") as npz:
        for key, value in s.to_dict().items():
            assert np.array_equal(npz[key], value), key
    # the held node a1 = 0.5 is node 3 of the full grid: the slice is the cube's plane there
    body = four_link.connection_grid(5, range=(-1.0, 1.0), slice=(1, 2), at_fixed={0: 0.5})
    assert np.array_equal(body.A, g.A[3]) and np.array_equal(body.ccf, g.ccf[3])
    with pytest.raises(ValueError, match="slice"):
        geoswim.System.preset("purcell").connection_grid(5, slice=(0, 1))


def test_the_coordinates_node_budget_says_when_it_applied(four_link: geoswim.System) -> None:
    # 33^3 = 35,937 nodes is over the budget of 32,768: 32 per axis (32^3 = 32,768)
    capped = geoswim.simulate(four_link, gait(), coords_nodes=33)
    assert isinstance(capped, geoswim.SimulationResultNd)
    assert capped.coords.nodes == 32 and capped.coords_capped and capped.coords_nodes_requested == 33
    c = capped.to_dict()["coords"]
    assert c["nodes"] == 32 and c["nodes_requested"] == 33 and c["capped"] is True
    # 9^3 is within it
    free = geoswim.simulate(four_link, gait(), coords_nodes=9)
    assert isinstance(free, geoswim.SimulationResultNd)
    assert free.coords.nodes == 9 and not free.coords_capped
    assert free.to_dict()["coords"]["capped"] is False
