"""Python and the CLI give the same numbers for the field commands (`connection`, `ccf`, with
body and optimal coordinates, at a shape and on a grid): the commands whose Python
counterparts are methods rather than functions. The data-path and gait commands are compared
in their own files (test_simulate, test_optimize, test_sweep, test_synth, test_logs,
test_empirical, test_optimal, test_diagnose)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import geoswim
from conftest import CliRunner

SHAPES = [(0.5, -0.3), (-1.2, 0.8), (0.0, 0.0)]


@pytest.mark.parametrize("preset", ["purcell", "serpenoid", "piecewise"])
@pytest.mark.parametrize("shape", SHAPES)
def test_connection_at_a_shape_is_the_clis(geoswim_cli: CliRunner, preset: str, shape: tuple[float, float]) -> None:
    at = f"{shape[0]},{shape[1]}"
    cli = geoswim_cli("connection", "--system", preset, "--at", at, "--json")
    s = geoswim.System.preset(preset)
    assert cli["convention"] == "xi = -A alpha_dot" and cli["coords"] == "body"
    np.testing.assert_allclose(s.connection(shape), np.array(cli["local_connection"]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(s.metric(shape), np.array(cli["metric"]), rtol=0, atol=1e-13)
    np.testing.assert_allclose(s.ccf(shape), np.array(cli["ccf"]), rtol=0, atol=1e-12)
    assert cli["total_length"] == pytest.approx(s.total_length(shape), abs=1e-14)
    # ccf --at reports the same CCF as connection --at
    ccf = geoswim_cli("ccf", "--system", preset, "--at", at, "--json")
    np.testing.assert_allclose(np.array(ccf["ccf"]), np.array(cli["ccf"]), rtol=0, atol=0)


def test_optimal_coordinate_ccf_is_the_clis(geoswim_cli: CliRunner) -> None:
    s = geoswim.System.preset("purcell")
    coords = geoswim.OptimalCoordinates(s)
    for shape in SHAPES[:2]:
        cli = geoswim_cli("ccf", "--system", "purcell", "--coords", "optimal", "--at", f"{shape[0]},{shape[1]}", "--json")
        assert cli["coords"] == "optimal"
        np.testing.assert_allclose(coords.ccf(shape), np.array(cli["ccf"]), rtol=0, atol=1e-10)
        # and it differs from the body-frame CCF in x, y (only the theta row is gauge-invariant)
        body = s.ccf(shape)
        assert abs(body[2] - cli["ccf"][2]) < 1e-8
        assert np.max(np.abs(body[:2] - np.array(cli["ccf"][:2]))) > 1e-4


def test_connection_grid_is_the_clis_archive(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "grid"
    summary = geoswim_cli(
        "connection", "--system", "serpenoid", "--grid", "7", "--range", "-3,3", "--out", str(out), "--plots", "none", "--json"
    )
    assert summary["arrays"]["A"] == [7, 7, 3, 2]
    archive = np.load(out / "connection.npz")
    grid = geoswim.System.preset("serpenoid").connection_grid(7, range=(-3.0, 3.0))
    for name, ours in [("alpha1", grid.alpha1), ("alpha2", grid.alpha2), ("A", grid.A), ("metric", grid.metric), ("ccf", grid.ccf)]:
        np.testing.assert_allclose(ours, archive[name], rtol=0, atol=1e-12, err_msg=name)
