"""geoswim.synth == geoswim synth (the same file, byte for byte; the same truth)."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import geoswim


def test_synth_equals_cli(tmp_path: Path, geoswim_cli: Any) -> None:
    out = tmp_path / "s.mcap"
    truth = tmp_path / "truth.csv"
    flags = ["--system", "piecewise", "--elongation", "quadratic:0.05", "--gait", "circle",
             "--radius", "1.5", "--center", "0.5,-0.25", "--periods", "1.5", "--rate", "100",
             "--noise-mm", "0.3", "--dropout-rate", "0.01", "--dropout-frames", "2",
             "--jitter-ms", "0.4", "--seed", "11", "--up", "y"]
    summary = geoswim_cli("synth", *flags, "--out", str(out), "--truth", str(truth), "--json")
    cli_bytes = out.read_bytes()
    shutil.move(str(out), str(tmp_path / "cli.mcap"))
    s = geoswim.System.preset("piecewise", elongation="quadratic:0.05")
    r = geoswim.synth(
        s, geoswim.Gait.circle(radius=1.5, center=(0.5, -0.25)), periods=1.5, rate=100.0,
        noise_mm=0.3, dropout_rate=0.01, dropout_frames=2.0, jitter_ms=0.4, seed=11, up="y",
        out=out,
    )
    assert out.read_bytes() == cli_bytes
    assert r.markers.n_frames == summary["frames"] and r.markers.n_markers == summary["markers"]
    cli_log = geoswim.read_log(tmp_path / "cli.mcap")
    assert cli_log.markers is not None
    assert np.array_equal(cli_log.markers.positions, r.markers.positions, equal_nan=True)
    assert np.array_equal(cli_log.markers.stamps_ns, r.markers.stamps_ns)
    assert cli_log.rig == r.rig
    # the truth table (written with 17 significant digits: exact)
    with open(truth) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=np.float64)
    assert header[:7] == ["stamp_ns", "x", "y", "theta", "vx", "vy", "omega"]
    assert np.array_equal(body[:, 0].astype(np.int64), r.stamps_ns)
    assert np.array_equal(body[:, 1:4], r.pose)
    assert np.array_equal(body[:, 4:7], r.body_velocity)
    assert np.array_equal(body[:, 7:9], r.shape)
    assert np.array_equal(body[:, 9:11], r.shape_velocity)
    assert np.array_equal(body[:, 11:13], r.arc_length)


def test_synth_shapes_and_determinism() -> None:
    s = geoswim.System.preset("piecewise")
    g = geoswim.Gait.circle(radius=1.0)
    a = geoswim.synth(s, g, periods=1.0, noise_mm=0.5, seed=4)
    b = geoswim.synth(s, g, periods=1.0, noise_mm=0.5, seed=4)
    c = geoswim.synth(s, g, periods=1.0, noise_mm=0.5, seed=5)
    n = a.markers.n_frames
    assert n == 121  # t = 0 .. 1 s inclusive
    assert a.markers.positions.shape == (n, 6, 3)
    assert a.pose.shape == (n, 3) and a.body_velocity.shape == (n, 3)
    assert a.shape.shape == (n, 2) and a.shape_velocity.shape == (n, 2)
    assert a.arc_length.shape == (n, 2)
    assert a.path is None
    assert np.array_equal(a.markers.positions, b.markers.positions)
    assert not np.array_equal(a.markers.positions, c.markers.positions)
    # the truth follows the gait: alpha(t) on the circle of radius 1
    assert np.allclose(np.hypot(a.shape[:, 0], a.shape[:, 1]), 1.0, atol=1e-9)
    assert a.times[1] == pytest.approx(1 / 120)


def test_synth_errors() -> None:
    s = geoswim.System.preset("piecewise")
    g = geoswim.Gait.circle(radius=1.0)
    with pytest.raises(geoswim.ConfigError, match="up"):
        geoswim.synth(s, g, up="x")
    with pytest.raises(geoswim.ConfigError, match="dropout_rate"):
        geoswim.synth(s, g, dropout_rate=1.5)
    with pytest.raises(geoswim.RigError):
        geoswim.synth(s, g, rig={"version": "2"})


def test_head_drag_override() -> None:
    base = geoswim.System.preset("piecewise")
    heavy = geoswim.System.preset("piecewise", head_drag=0.5)
    assert heavy != base
    assert "head_drag" in heavy.to_toml()
    assert not np.array_equal(heavy.connection([1.0, 0.5]), base.connection([1.0, 0.5]))
    assert geoswim.System.from_toml_string(heavy.to_toml()) == heavy
    with pytest.raises(geoswim.ConfigError, match="head_drag"):
        geoswim.System.preset("piecewise", head_drag=-1.0)
