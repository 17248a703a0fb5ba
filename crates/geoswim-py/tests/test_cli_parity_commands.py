"""Every CLI command with a Python counterpart gives Python's values, key for key.

The libraries own typed results whose serialisation is the CLI's ``--json`` (geoswim-core's
``SimulationReport``, ``OptimizationReport``, ``SweepTable``, …; geoswim-datadriven's
``DiagnosisReport``), and Python builds its objects from the same serialisation. Where Python
has such an object its ``to_dict()`` is compared with the CLI's JSON as a whole, in the
command's own test file; :data:`COMPARED` names those tests, and
:func:`test_every_command_is_compared` checks that every command of ``geoswim --help`` is
either in it or has no Python counterpart. The commands whose Python counterparts are
methods and arrays rather than a result object (``connection``, ``ccf``, ``coords``,
``synth``) are compared here, every key of their JSON against the Python value it states.
"""

from __future__ import annotations

import math
import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest

import geoswim
from conftest import CliRunner, assert_same_json

TESTS = Path(__file__).resolve().parent
CONVENTION = "xi = -A alpha_dot"

# command -> the tests that compare its --json (every key) with Python: (file, test function)
COMPARED: Dict[str, List[Tuple[str, str]]] = {
    "connection": [
        ("test_cli_parity_commands.py", "test_connection_at_every_key"),
        ("test_cli_parity_commands.py", "test_connection_grid_summary_every_key"),
        ("test_cli_parity.py", "test_connection_grid_is_the_clis_archive"),
    ],
    "ccf": [
        ("test_cli_parity_commands.py", "test_connection_at_every_key"),
        ("test_cli_parity.py", "test_optimal_coordinate_ccf_is_the_clis"),
    ],
    "coords": [("test_cli_parity_commands.py", "test_coords_every_key")],
    "simulate": [
        ("test_simulate.py", "test_python_equals_cli_bit_for_bit"),
        ("test_simulate.py", "test_fourier_and_gait_files_equal_cli"),
        ("test_ndim.py", "test_four_link_simulation_equals_cli"),
        ("test_empirical_system.py", "test_grid_coords_simulate_and_optimize_run_on_the_data"),
    ],
    "optimize": [
        ("test_optimize.py", "test_python_equals_cli_bit_for_bit"),
        ("test_optimize.py", "test_displacement_objective_with_a_seed_equals_cli"),
        ("test_optimize.py", "test_unconstrained_displacement_equals_cli_and_beats_the_efficient_gait"),
        ("test_ndim.py", "test_four_link_optimises_in_the_base_frame"),
    ],
    "sweep": [("test_sweep.py", "test_python_equals_cli_bit_for_bit")],
    "synth": [
        ("test_cli_parity_commands.py", "test_synth_every_key"),
        ("test_synth.py", "test_synth_equals_cli"),
    ],
    "empirical": [
        ("test_empirical.py", "test_empirical_equals_cli_npz"),
        ("test_empirical_nd.py", "test_python_equals_cli"),
    ],
    "diagnose": [("test_diagnose.py", "test_diagnose_finds_the_withheld_elongation_and_matches_the_cli")],
    "convert": [("test_logs.py", "test_convert_equals_cli")],
}

# commands without a Python counterpart, and why
WITHOUT_PYTHON = {
    "animate": "draws a GIF; Python draws with its own tools",
    "shape-space": "draws the shape-space icon figure only",
    "demo": "runs the other commands in order and writes a web page",
    "man": "prints docs/cli.md",
}


def test_every_command_is_compared(cli_binary: str) -> None:
    """``geoswim --help`` lists the commands; each is compared, or has no Python counterpart,
    and every comparison named exists."""
    text = subprocess.run([cli_binary, "--help"], capture_output=True, text=True, check=True).stdout
    block = text.split("Commands:", 1)[1].split("\n\n", 1)[0]
    commands = {m.group(1) for m in re.finditer(r"^  ([a-z][a-z-]*)\s", block, re.MULTILINE)} - {"help"}
    assert {"simulate", "optimize", "sweep", "diagnose"} <= commands, commands
    assert commands == set(COMPARED) | set(WITHOUT_PYTHON), (
        f"uncompared: {sorted(commands - set(COMPARED) - set(WITHOUT_PYTHON))}, "
        f"gone: {sorted(set(COMPARED) | set(WITHOUT_PYTHON) - commands)}"
    )
    for command, tests in COMPARED.items():
        for file, name in tests:
            assert re.search(rf"^def {name}\(", (TESTS / file).read_text(), re.MULTILINE), (command, file, name)


def _base_frame(s: geoswim.System) -> str:
    return str(tomllib.loads(s.to_toml())["base_frame"])


@pytest.mark.parametrize(
    ("preset", "overrides", "shape", "kink"),
    [
        ("purcell", {}, (0.5, -0.3), False),
        ("serpenoid", {"base_frame": "center"}, (-1.2, 0.8), False),
        ("piecewise", {"elongation": "quadratic:0.05", "drag_ratio": 3.0}, (0.7, 0.4), False),
        # on the kink plane alpha1 = 0 of lambda = 1 + b |kappa| (docs/interfaces.md §9)
        ("piecewise", {"elongation": "absolute:0.2"}, (0.0, 0.6), True),
    ],
)
def test_connection_at_every_key(
    geoswim_cli: CliRunner, preset: str, overrides: Dict[str, Any], shape: Tuple[float, float], kink: bool
) -> None:
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in overrides.items()]
    at = f"--at={shape[0]!r},{shape[1]!r}"
    s = geoswim.System.preset(preset, **overrides)
    a = s.connection(shape)
    ccf = s.ccf(shape)
    ours = {
        "system": s.name,
        "shape": list(shape),
        "coords": "body",
        "base_frame": _base_frame(s),
        "convention": CONVENTION,
        "local_connection": a.tolist(),
        "body_velocity_jacobian": (-a).tolist(),
        "metric": s.metric(shape).tolist(),
        "ccf": ccf.tolist(),
        "total_length": s.total_length(shape),
        "kink": kink,
    }
    cli = geoswim_cli("connection", "--system", preset, *flags, at, "--json")
    assert_same_json(ours, cli, rel=1e-13, abs_tol=1e-13)
    # ccf --at prints the keys of the CCF only
    ccf_keys = ("system", "shape", "coords", "base_frame", "convention", "ccf")
    assert geoswim_cli("ccf", "--system", preset, *flags, at, "--json") == {k: cli[k] for k in ccf_keys}
    # optimal coordinates: A_opt and DA_opt of the same shape, the metric and length unchanged
    oc = geoswim.OptimalCoordinates(s, nodes=11)
    optimal = ["--coords", "optimal", "--coords-nodes", "11", at, "--json"]
    a_opt = oc.connection(shape)
    ours.update(
        coords="optimal",
        local_connection=a_opt.tolist(),
        body_velocity_jacobian=(-a_opt).tolist(),
        ccf=oc.ccf(shape).tolist(),
    )
    opt = geoswim_cli("connection", "--system", preset, *flags, *optimal)
    assert_same_json(ours, opt, rel=1e-10, abs_tol=1e-10)
    opt_ccf = geoswim_cli("ccf", "--system", preset, *flags, *optimal)
    assert_same_json({k: ours[k] for k in ccf_keys}, opt_ccf, rel=1e-10, abs_tol=1e-10)


def test_connection_grid_summary_every_key(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "grid"
    s = geoswim.System.preset("piecewise", base_frame="com-mean")
    cli = geoswim_cli(
        "connection", "--system", "piecewise", "--base-frame", "com-mean", "--grid", "5", "--range", "-2,3",
        "--out", str(out), "--plots", "none", "--json",
    )
    grid = s.connection_grid(5, range=(-2.0, 3.0))
    ours = {
        "system": s.name,
        "coords": "body",
        "base_frame": _base_frame(s),
        "convention": CONVENTION,
        "grid": {
            "n": grid.n,
            "range": [[float(grid.alpha1[0, 0]), float(grid.alpha1[-1, 0])],
                      [float(grid.alpha2[0, 0]), float(grid.alpha2[0, -1])]],
            "indexing": "ij: A[i, j] is at (alpha1[i, j], alpha2[i, j])",
        },
        "arrays": {k: list(np.shape(v)) for k, v in grid.to_dict().items()},
        # every file the command wrote but its summary
        "files": sorted(p.name for p in out.iterdir() if p.name != "connection.json"),
    }
    cli["files"] = sorted(cli["files"])
    assert_same_json(ours, cli)


def test_coords_every_key(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    n, lo, hi = 9, -4.0, 4.0
    cli = geoswim_cli(
        "coords", "--system", "serpenoid", "--coords-nodes", str(n), "--coords-range", f"{lo},{hi}",
        "--out", str(tmp_path), "--json",
    )
    s = geoswim.System.preset("serpenoid")
    oc = geoswim.OptimalCoordinates(s, nodes=n, range=(lo, hi))
    # mean over the n x n nodes of the squared norm of each row of A (body) and A_opt
    body = s.connection_grid(n, range=(lo, hi)).A
    opt = oc.grid(n, range=(lo, hi)).A
    msq = lambda a: dict(zip(("x", "y", "theta"), np.mean(np.sum(a**2, axis=-1), axis=(0, 1)).tolist()))  # noqa: E731
    ours = {
        "system": s.name,
        "nodes": oc.nodes,
        "domain": [list(r) for r in oc.domain],
        "reference": list(oc.reference),
        "convention": "g_opt = g beta(alpha); A_opt = Ad_{beta^-1} A - J_beta; xi = -A alpha_dot",
        "mean_square_connection": {"body": msq(body), "optimal": msq(opt)},
        "arrays": {"alpha1": [n, n], "alpha2": [n, n], "beta": list(oc.nodal_beta().shape)},
        "files": sorted(p.name for p in tmp_path.iterdir() if p.name != "coords.json"),
    }
    cli["files"] = sorted(cli["files"])
    assert_same_json(ours, cli, rel=1e-12, abs_tol=1e-15)
    # the optimal coordinates shrink every row of the connection (what they are for)
    for row in ("x", "y", "theta"):
        assert cli["mean_square_connection"]["optimal"][row] <= cli["mean_square_connection"]["body"][row]


def test_synth_every_key(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "s.mcap"
    rate, seed = 80.0, 9
    cli = geoswim_cli(
        "synth", "--system", "serpenoid", "--gait", "circle", "--radius", "2", "--periods", "1",
        "--rate", repr(rate), "--noise-mm", "0.2", "--dropout-rate", "0.05", "--seed", str(seed),
        "--out", str(out), "--json",
    )
    s = geoswim.System.preset("serpenoid")
    r = geoswim.synth(
        s, geoswim.Gait.circle(2.0), periods=1.0, rate=rate, noise_mm=0.2, dropout_rate=0.05, seed=seed,
        out=tmp_path / "py.mcap",
    )
    visible = np.all(np.isfinite(r.markers.positions), axis=-1)
    ours = {
        "log": str(out),
        "system": s.name,
        "frames": r.markers.n_frames,
        "markers": r.markers.n_markers,
        "visible_fraction": float(visible.sum()) / visible.size,
        "rate_hz": rate,
        "seed": seed,
    }
    assert_same_json(ours, cli)
    assert 0.0 < cli["visible_fraction"] < 1.0 and not math.isclose(cli["visible_fraction"], 1.0)
    # the library's typed summary is the CLI's JSON, the log aside
    assert_same_json({**r.summary, "log": str(out)}, cli)
    assert r.summary["log"] == str(tmp_path / "py.mcap")
    # the log itself, byte for byte: test_synth.py::test_synth_equals_cli
