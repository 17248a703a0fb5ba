"""simulate: Python == CLI bit for bit, reference values, symmetries, shapes, errors, the GIL."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import List

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import geoswim
from conftest import CliRunner


@pytest.fixture(scope="module")
def purcell() -> geoswim.System:
    return geoswim.System.preset("purcell")


@pytest.fixture(scope="module")
def purcell_coords(purcell: geoswim.System) -> geoswim.OptimalCoordinates:
    return geoswim.OptimalCoordinates(purcell, nodes=11)


# ------------------------------------------------------------ Python == CLI


@pytest.mark.parametrize(
    ("cli_args", "system", "gait", "kwargs"),
    [
        (
            ["--system", "purcell", "--gait", "circle", "--radius", "1"],
            lambda: geoswim.System.preset("purcell"),
            lambda: geoswim.Gait.circle(radius=1.0),
            {},
        ),
        (
            ["--system", "serpenoid", "--gait", "ellipse", "--axes", "5,3", "--tilt", "30",
             "--center", "0.5,-0.5", "--coords-nodes", "15", "--periods", "2"],
            lambda: geoswim.System.preset("serpenoid"),
            lambda: geoswim.Gait.ellipse((5.0, 3.0), center=(0.5, -0.5), tilt=math.radians(30.0)),
            {"coords_nodes": 15, "periods": 2},
        ),
        (
            ["--system", "piecewise", "--elongation", "quadratic:0.05", "--drag-ratio", "3",
             "--gait", "circle", "--radius", "1.5", "--center", "0.2,0.1", "--tolerance", "1e-8",
             "--coords-nodes", "13", "--coords-range", "-3,3"],
            lambda: geoswim.System.preset("piecewise", elongation="quadratic:0.05", drag_ratio=3.0),
            lambda: geoswim.Gait.circle(1.5, center=(0.2, 0.1)),
            {"tolerance": 1e-8, "coords_nodes": 13, "coords_range": (-3.0, 3.0)},
        ),
    ],
    ids=["purcell-circle", "serpenoid-ellipse-2-periods", "piecewise-elongated"],
)
def test_python_equals_cli_bit_for_bit(
    geoswim_cli: CliRunner, cli_args: List[str], system: object, gait: object, kwargs: dict  # type: ignore[type-arg]
) -> None:
    cli = geoswim_cli("simulate", *cli_args, "--json")
    r = geoswim.simulate(system(), gait(), **kwargs)  # type: ignore[operator]
    assert r.to_dict() == cli  # every key, every float exactly


def test_fourier_and_gait_files_equal_cli(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    gait = geoswim.Gait.fourier([0.2, -0.1], [[1.0, 0.25], [0.0, 0.1]], [[0.0, -0.3], [1.0, 0.0]])
    coeffs = tmp_path / "coeffs.json"
    d = gait.to_dict()
    coeffs.write_text(json.dumps({"mean": d["mean"], "cos": d["cos"], "sin": d["sin"]}))
    cli = geoswim_cli("simulate", "--system", "purcell", "--gait", "fourier", "--coeffs", str(coeffs), "--json")
    assert geoswim.simulate(geoswim.System.preset("purcell"), gait).to_dict() == cli
    poly = geoswim.Gait.polygon([[-1.0, -1.0], [1.5, -0.5], [0.5, 1.0]], order=6)
    toml = tmp_path / "gait.toml"
    toml.write_text(
        'version = 1\n[gait]\ntype = "polygon"\norder = 6\n'
        "points = [[-1.0, -1.0], [1.5, -0.5], [0.5, 1.0]]\n"
    )
    cli = geoswim_cli("simulate", "--system", "purcell", "--gait", str(toml), "--json")
    assert geoswim.simulate(geoswim.System.preset("purcell"), poly).to_dict() == cli


# ------------------------------------------------------------ reference values


def test_serpenoid_reference_program_circle() -> None:
    """crates/geoswim-core/tests/it/simulation.rs: the reference program's radius-6 circle
    (clockwise from (-6, 0)) moves the center frame by x = +0.1647 per cycle."""
    s = geoswim.System.preset("serpenoid", base_frame="center")
    theirs = geoswim.Gait.fourier([0.0, 0.0], [[-6.0], [0.0]], [[0.0], [6.0]])
    r = geoswim.simulate(s, theirs, coords_nodes=11)
    assert abs(r.displacement[0] - 0.1647) < 2e-4
    assert r.converged


# ------------------------------------------------------------ symmetries and shapes


@settings(max_examples=12)
@given(
    radius=st.floats(min_value=0.2, max_value=2.0),
    c1=st.floats(min_value=-1.0, max_value=1.0),
    c2=st.floats(min_value=-1.0, max_value=1.0),
)
def test_reversing_a_gait_negates_the_bvi(
    purcell: geoswim.System, purcell_coords: geoswim.OptimalCoordinates, radius: float, c1: float, c2: float
) -> None:
    """BVI = -oint A dalpha changes sign with the sense of the loop; the cost does not;
    the net displacement of the reversed loop is the inverse pose."""
    g = geoswim.Gait.circle(radius, center=(c1, c2))
    fwd = geoswim.simulate(purcell, g, coords=purcell_coords)
    back = geoswim.simulate(purcell, g.reversed(), coords=purcell_coords)
    assert np.allclose(fwd.bvi, -back.bvi, atol=1e-9)
    assert np.allclose(fwd.cbvi, -back.cbvi, atol=1e-9)
    assert fwd.cost == pytest.approx(back.cost, abs=1e-9)
    x, y, th = fwd.displacement
    inv = np.array([-(math.cos(th) * x + math.sin(th) * y), math.sin(th) * x - math.cos(th) * y, -th])
    assert np.allclose(back.displacement, inv, atol=1e-9)


def test_result_shapes_and_identities(purcell: geoswim.System, purcell_coords: geoswim.OptimalCoordinates) -> None:
    r = geoswim.simulate(purcell, geoswim.Gait.circle(1.0), periods=2, coords=purcell_coords, trajectory_samples=50)
    for v in (r.displacement, r.displacement_optimal, r.bvi, r.bvi_optimal, r.cbvi):
        assert v.shape == (3,) and v.dtype == np.float64
    assert r.trajectory.shape == (101, 4) and r.trajectory_optimal.shape == (101, 4)
    assert np.array_equal(r.trajectory[0], [0.0, 0.0, 0.0, 0.0])
    assert r.trajectory[-1, 0] == 2.0 and np.allclose(r.trajectory[-1, 1:], r.displacement, atol=1e-14)
    # efficiency = displacement_optimal / cost, exactly as the core divides
    assert np.array_equal(r.efficiency.as_array(), r.displacement_optimal / r.cost)
    assert r.efficiency == {"x": r.efficiency.x, "y": r.efficiency.y, "theta": r.efficiency.theta}
    assert r.efficiency["theta"] == r.efficiency.theta and len(r.efficiency) == 3
    assert json.loads(json.dumps(r.to_dict())) == r.to_dict()
    assert r.coords is purcell_coords and r.periods == 2 and r.converged


# ------------------------------------------------------------ errors and the GIL


def test_errors(purcell: geoswim.System, purcell_coords: geoswim.OptimalCoordinates) -> None:
    three = geoswim.Gait.fourier([0.0, 0.0, 0.0], [[1.0], [0.0], [0.0]], [[0.0], [1.0], [0.0]])
    with pytest.raises(geoswim.ShapeError, match="3 coordinates"):
        geoswim.simulate(purcell, three, coords=purcell_coords)
    other = geoswim.OptimalCoordinates(geoswim.System.preset("purcell", drag_ratio=3.0), nodes=5)
    with pytest.raises(ValueError, match="another system"):
        geoswim.simulate(purcell, geoswim.Gait.circle(1.0), coords=other)
    with pytest.raises(ValueError, match="tolerance"):
        geoswim.simulate(purcell, geoswim.Gait.circle(1.0), tolerance=-1.0, coords=purcell_coords)
    with pytest.raises(geoswim.ConfigError, match="periods"):
        geoswim.simulate(purcell, geoswim.Gait.circle(1.0), periods=0, coords=purcell_coords)
    with pytest.raises(geoswim.ConfigError, match="singular"):
        # no lateral drag: the optimal coordinates cannot be solved for
        geoswim.simulate(geoswim.System.preset("purcell", drag_ratio=0.0), geoswim.Gait.circle(1.0), coords_nodes=5)
    with pytest.raises(TypeError):
        geoswim.simulate(purcell, {"type": "circle"}, coords=purcell_coords)  # type: ignore[arg-type]


def test_simulate_releases_the_gil(purcell: geoswim.System, purcell_coords: geoswim.OptimalCoordinates) -> None:
    """While a long simulation runs in another thread, this thread keeps running Python."""
    done = threading.Event()

    def work() -> None:
        geoswim.simulate(purcell, geoswim.Gait.circle(2.0), tolerance=1e-14, coords=purcell_coords, max_steps=1 << 17)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
    t.join()
    assert ticks > 1000
