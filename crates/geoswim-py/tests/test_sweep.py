"""sweep: Python == CLI bit for bit, configurations, chains, and a dask.distributed run."""

from __future__ import annotations

import pickle
import random
from pathlib import Path

import pytest

import geoswim
from conftest import CliRunner

# Four values of b (two chains of two), small grids: seconds, not minutes.
SMALL = geoswim.SweepConfig(
    systems=("piecewise",), elongations=("quadratic", "absolute"), steps=2, coords_nodes=7, order=1
)


@pytest.fixture(scope="module")
def serial() -> geoswim.SweepTable:
    return geoswim.sweep(SMALL)


def test_python_equals_cli_bit_for_bit(geoswim_cli: CliRunner, serial: geoswim.SweepTable, tmp_path: Path) -> None:
    f = tmp_path / "sweep.toml"
    f.write_text(
        'version = 1\nsystems = ["piecewise"]\nelongations = ["quadratic", "absolute"]\n'
        "steps = 2\ncoords_nodes = 7\norder = 1\n"
    )
    cli = geoswim_cli("sweep", "--config", str(f), "--out", str(tmp_path / "out"), "--json")
    assert serial.to_dict() == cli
    assert geoswim.SweepConfig.from_toml(f) == SMALL


def test_table(serial: geoswim.SweepTable) -> None:
    assert [(r.elongation, r.b) for r in serial.rows] == [
        ("quadratic", 0.0), ("quadratic", 0.101), ("absolute", 0.0), ("absolute", 0.318)
    ]
    for r in serial.rows:
        assert r.extensible.efficiency == r.extensible.displacement / r.extensible.cost
        assert r.extensible.gait.kind == "fourier"
        assert r.twin_length == geoswim.rms_length(
            geoswim.System.preset("piecewise", elongation=f"{r.elongation}:{r.b!r}"), r.extensible.gait
        )
    assert serial.rows[0].twin_length == pytest.approx(1.0, abs=1e-12)  # b = 0: inextensible
    assert len(serial.chain("piecewise", "absolute")) == 2
    assert pickle.loads(pickle.dumps(serial)).to_dict() == serial.to_dict()


def test_config() -> None:
    default = geoswim.SweepConfig()
    assert default.to_dict() == geoswim.SweepConfig.from_toml_string("version = 1\n").to_dict()
    assert default.steps == 20 and default.b_max_quadratic == 0.101 and default.optimisation_count == 160
    assert SMALL.b_values("absolute") == [0.0, 0.318]
    assert pickle.loads(pickle.dumps(SMALL)) == SMALL and hash(SMALL) == hash(pickle.loads(pickle.dumps(SMALL)))
    chains = SMALL.chains()
    assert [(c.systems, c.elongations) for c in chains] == [(("piecewise",), ("quadratic",)), (("piecewise",), ("absolute",))]
    with pytest.raises(geoswim.ConfigError, match="steps"):
        geoswim.SweepConfig(steps=0)
    with pytest.raises(geoswim.ConfigError, match="unknown name 'snail'"):
        geoswim.SweepConfig(systems=("snail",))
    with pytest.raises(geoswim.ConfigError, match="direction"):
        geoswim.SweepConfig(direction="z")
    # the core parses the direction once and writes its name (as the CLI's sweep.json does)
    assert geoswim.SweepConfig(direction="θ").direction == "theta"
    assert geoswim.SweepConfig.from_toml_string('version = 1\ndirection = "θ"\n').to_dict()["direction"] == "theta"
    with pytest.raises(geoswim.ConfigError, match="stepz"):
        geoswim.SweepConfig.from_toml_string("version = 1\nstepz = 3\n")
    with pytest.raises(FileNotFoundError):
        geoswim.SweepConfig.from_toml("/nowhere/sweep.toml")


def test_window() -> None:
    assert geoswim.SweepConfig().window == "preset"
    thesis = geoswim.SweepConfig.from_toml_string('version = 1\nwindow = "thesis"\n')
    assert thesis.window == "thesis" and thesis.to_dict()["window"] == "thesis"
    fixed = geoswim.SweepConfig.from_toml_string("version = 1\nwindow = [-8, 8]\n")
    assert fixed.window == (-8.0, 8.0) and fixed.to_dict()["window"] == [-8.0, 8.0]
    assert geoswim.SweepConfig.from_dict(fixed.to_dict()) == fixed
    with pytest.raises(geoswim.ConfigError, match="window"):
        geoswim.SweepConfig(window="sysplotter")
    with pytest.raises(geoswim.ConfigError, match="window"):
        geoswim.SweepConfig(window=(5.0, -5.0))
    # the window reaches the optimisations: every row records the thesis's ±⌈30b + 12⌉
    small = geoswim.SweepConfig(
        systems=("piecewise",), elongations=("quadratic",), steps=2, coords_nodes=7, order=1, window="thesis"
    )
    rows = geoswim.sweep(small).rows
    assert [r.window for r in rows] == [(-12.0, 12.0), (-16.0, 16.0)]


def test_drag_ratio() -> None:
    assert geoswim.SweepConfig().drag_ratio is None and "drag_ratio" not in geoswim.SweepConfig().to_dict()
    c = geoswim.SweepConfig.from_toml_string("version = 1\ndrag_ratio = 1.8\n")
    assert c.drag_ratio == 1.8 and c.to_dict()["drag_ratio"] == 1.8
    assert geoswim.SweepConfig.from_dict(c.to_dict()) == c
    with pytest.raises(geoswim.ConfigError, match="drag_ratio"):
        geoswim.SweepConfig(drag_ratio=0.0)
    # the ratio reaches the optimisations: r = 1.8 and r = 2 give different optima
    small = dict(systems=("piecewise",), elongations=("quadratic",), steps=1, coords_nodes=7, order=1)
    a = geoswim.sweep(geoswim.SweepConfig(**small, drag_ratio=1.8)).rows[0]  # type: ignore[arg-type]
    b = geoswim.sweep(geoswim.SweepConfig(**small)).rows[0]  # type: ignore[arg-type]
    assert abs(a.extensible.efficiency - b.extensible.efficiency) > 1e-3


def test_chains_combine_to_the_serial_table(serial: geoswim.SweepTable) -> None:
    parts = [geoswim.sweep(c) for c in SMALL.chains()]
    random.Random(1).shuffle(parts)
    assert geoswim.SweepTable.combine(SMALL, parts).to_dict() == serial.to_dict()
    assert geoswim.sweep(SMALL, map=map).to_dict() == serial.to_dict()
    with pytest.raises(ValueError, match="missing"):
        geoswim.SweepTable.combine(SMALL, parts[:1])
    with pytest.raises(ValueError, match="twice"):
        geoswim.SweepTable.combine(SMALL, parts + parts[:1])


def test_dask_distributed_gives_the_serial_numbers(serial: geoswim.SweepTable) -> None:
    """The chains run in two dask worker processes; the table is the serial one, exactly."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        futures = client.map(geoswim.sweep, SMALL.chains())
        table = geoswim.SweepTable.combine(SMALL, client.gather(futures))
        workers = client.run(lambda: __import__("os").getpid())
    assert len(set(workers.values())) == 2
    assert table.to_dict() == serial.to_dict()
