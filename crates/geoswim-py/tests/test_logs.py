"""geoswim.read_log / read_recording / write_log / convert and the Rig (docs/interfaces.md section 5)."""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest

import geoswim

ROOT = Path(__file__).resolve().parents[3]
REAL = ROOT / "tests" / "fixtures" / "real"
MOTIVE_121 = REAL / "motive_csv" / "hmv-s16_sample_optitrack_take_fmt1.21.csv"


@pytest.fixture(scope="module")
def synth_log(tmp_path_factory: pytest.TempPathFactory) -> geoswim.SynthResult:
    out = tmp_path_factory.mktemp("logs") / "circle.mcap"
    return geoswim.synth(
        geoswim.System.preset("piecewise"),
        geoswim.Gait.circle(radius=1.5),
        periods=1.0,
        noise_mm=0.2,
        dropout_rate=0.02,
        seed=3,
        out=out,
    )


def test_read_motive_121_fixture() -> None:
    m = geoswim.read_recording(MOTIVE_121)
    assert m.n_frames == 250
    assert m.rate_hz == 120.0
    assert m.provenance["source_format"] == "motive-csv"
    assert m.positions.shape == (250, m.n_markers, 3)
    assert m.positions.dtype == np.float64 and m.stamps_ns.dtype == np.int64
    assert m.visible.shape == (250, m.n_markers)
    assert np.array_equal(m.visible, np.isfinite(m.positions).all(axis=-1))
    assert m.times[0] == 0.0 and m.times[-1] == pytest.approx(249 / 120, rel=1e-6)
    assert np.all(np.diff(m.stamps_ns) > 0)


@pytest.mark.parametrize(
    "path, fmt",
    [
        (REAL / "vicon_csv" / "pyomeca_markers.csv", "vicon-csv"),
        (REAL / "c3d" / "pyomeca_markers_analogs.c3d", "c3d"),
        (REAL / "c3d" / "c3dorg_sample02_pc_real.c3d", "c3d"),
    ],
)
def test_read_real_recordings(path: Path, fmt: str) -> None:
    m = geoswim.read_recording(path)
    assert m.provenance["source_format"] == fmt
    assert m.n_frames > 0 and m.n_markers > 0
    assert m.positions.shape == (m.n_frames, m.n_markers, 3)


def test_read_real_mcap_without_markers() -> None:
    log = geoswim.read_log(REAL / "mcap" / "rosbag2__talker.mcap")
    assert log.markers is None
    assert log.rig is None
    assert any(c["topic"] for c in log.channels)
    assert all(c["message_encoding"] == "cdr" for c in log.channels)


def test_read_log_of_synth(synth_log: geoswim.SynthResult) -> None:
    assert synth_log.path is not None
    log = geoswim.read_log(synth_log.path)
    assert log.markers is not None and log.rig == synth_log.rig
    assert log.markers.labels == synth_log.markers.labels
    assert np.array_equal(log.markers.stamps_ns, synth_log.markers.stamps_ns)
    assert np.array_equal(log.markers.positions, synth_log.markers.positions, equal_nan=True)
    assert not log.markers.visible.all()  # dropouts stay gaps
    assert [c["topic"] for c in log.channels] == ["/mocap/markers"]
    assert log.metadata["geoswim"]["source_format"] == "synth"
    assert "geoswim.rig" in log.metadata
    assert len(log.states) == 0


def test_write_read_round_trip_exact(tmp_path: Path, synth_log: geoswim.SynthResult) -> None:
    for compression in ("zstd", "lz4", "none"):
        p = tmp_path / f"rt_{compression}.mcap"
        geoswim.write_log(p, synth_log.markers, synth_log.rig, compression=compression)
        back = geoswim.read_log(p)
        assert back.markers is not None
        assert np.array_equal(back.markers.positions, synth_log.markers.positions, equal_nan=True)
        assert np.array_equal(back.markers.frame_numbers, synth_log.markers.frame_numbers)
        assert back.rig == synth_log.rig


def test_python_mcap_decodes_written_log(tmp_path: Path, synth_log: geoswim.SynthResult) -> None:
    """The reference Python readers (mcap + mcap_ros2) see the same markers."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    p = tmp_path / "for_python.mcap"
    geoswim.write_log(p, synth_log.markers, synth_log.rig)
    m = synth_log.markers
    index = {label: j for j, label in enumerate(m.labels)}
    frames = 0
    with open(p, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(topics=["/mocap/markers"]):
            assert schema is not None and schema.name == "mocap4r2_msgs/msg/Markers"
            assert channel.message_encoding == "cdr"
            k = frames
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert stamp == m.stamps_ns[k]
            assert msg.frame_number == m.frame_numbers[k]
            seen = set()
            for marker in msg.markers:
                j = index[marker.marker_name]
                seen.add(j)
                t = marker.translation
                assert (t.x, t.y, t.z) == tuple(m.positions[k, j])
            assert seen == set(np.flatnonzero(m.visible[k]))
            frames += 1
        meta = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
    assert frames == m.n_frames
    assert meta["geoswim.rig"] == synth_log.rig.to_metadata()


def test_markers_from_arrays_round_trip(tmp_path: Path) -> None:
    pos = np.zeros((3, 2, 3))
    pos[:, 1, 0] = [0.1, 0.2, 0.3]
    pos[1, 0, :] = np.nan
    m = geoswim.Markers.from_arrays(["p", "q"], [0, 10_000_000, 20_000_000], pos, rate_hz=100.0)
    geoswim.write_log(tmp_path / "a.mcap", m)
    back = geoswim.read_log(tmp_path / "a.mcap").markers
    assert back is not None
    assert np.array_equal(back.positions, pos, equal_nan=True)
    assert back.rate_hz == 100.0
    bad = np.array(pos)
    bad[0, 0, 0] = np.nan  # partly missing point
    with pytest.raises(geoswim.DataError, match="partly missing"):
        geoswim.write_log(tmp_path / "b.mcap", geoswim.Markers.from_arrays(["p", "q"], [0, 1, 2], bad))


def _cli_summary_matches(py: Dict[str, Any], cli: Dict[str, Any]) -> None:
    py = dict(py)
    cli = dict(cli)
    py.pop("output")
    cli.pop("output")
    assert py == cli


@pytest.mark.parametrize(
    "source, extra",
    [
        (MOTIVE_121, []),
        (REAL / "vicon_csv" / "pyomeca_markers.csv", ["--up", "z"]),
        (REAL / "c3d" / "c3dorg_sample02_pc_int.c3d", ["--units", "mm"]),
    ],
)
def test_convert_equals_cli(tmp_path: Path, geoswim_cli: Any, source: Path, extra: list[str]) -> None:
    cli_out = tmp_path / "cli.mcap"
    py_out = tmp_path / "py.mcap"
    cli = geoswim_cli("convert", str(source), str(cli_out), "--json", *extra)
    kw: Dict[str, Any] = {}
    if "--up" in extra:
        kw["up"] = extra[extra.index("--up") + 1]
    if "--units" in extra:
        kw["units"] = extra[extra.index("--units") + 1]
    py = geoswim.convert(source, py_out, **kw)
    _cli_summary_matches(py, cli)
    assert py_out.read_bytes() == cli_out.read_bytes()


def test_convert_with_rig_equals_cli(tmp_path: Path, geoswim_cli: Any, synth_log: geoswim.SynthResult) -> None:
    assert synth_log.path is not None
    rig_toml = tmp_path / "rig.toml"
    rig = synth_log.rig
    lines = [f'version = "{rig.version}"', f'shape_model = "{rig.shape_model}"',
             f"body_length_m = {rig.body_length_m!r}"]
    for a in rig.actuators:
        lines += ["[[actuators]]", f'name = "{a.name}"',
                  "markers = [" + ", ".join(f'"{m}"' for m in a.markers) + "]",
                  "marker_s = [" + ", ".join(repr(s) for s in a.marker_s) + "]"]
    rig_toml.write_text("\n".join(lines) + "\n")
    assert geoswim.Rig.from_toml(rig_toml) == rig
    cli = geoswim_cli("convert", synth_log.path, str(tmp_path / "c.mcap"), "--rig", str(rig_toml), "--json")
    py = geoswim.convert(synth_log.path, tmp_path / "p.mcap", rig=rig_toml)
    _cli_summary_matches(py, cli)
    assert (tmp_path / "p.mcap").read_bytes() == (tmp_path / "c.mcap").read_bytes()
    py2 = geoswim.convert(synth_log.path, tmp_path / "p2.mcap", rig=rig)
    assert (tmp_path / "p2.mcap").read_bytes() == (tmp_path / "c.mcap").read_bytes()
    assert py2["frames"] == py["frames"]


# ---------------------------------------------------------------------------- rig


def test_rig_default_and_dict_round_trip() -> None:
    rig = geoswim.Rig.piecewise_default(2, 0.22)
    assert rig.actuators[0].marker_s == pytest.approx((-0.45, -0.25, -0.05), abs=1e-15)
    assert rig.marker_labels == ("a1:0", "a1:1", "a1:2", "a2:0", "a2:1", "a2:2")
    assert rig.n_shape == 2
    assert geoswim.Rig.from_dict(rig.to_dict()) == rig
    assert pickle.loads(pickle.dumps(rig)) == rig
    assert set(rig.to_metadata()) == {"version", "shape_model", "body_length_m", "actuators"}


def test_rig_errors(tmp_path: Path) -> None:
    d = geoswim.Rig.piecewise_default(2, 0.22).to_dict()
    d["body_lenght_m"] = d.pop("body_length_m")
    with pytest.raises(geoswim.RigError, match="body_lenght_m"):
        geoswim.Rig.from_dict(d)
    d = geoswim.Rig.piecewise_default(2, 0.22).to_dict()
    d["actuators"][1]["marker_s"] = [0.1, 0.2]
    with pytest.raises(geoswim.RigError, match=r"actuators\[1\] \(a2\)\.marker_s"):
        geoswim.Rig.from_dict(d)
    bad = tmp_path / "rig.toml"
    bad.write_text('version = "1"\nshape_modle = "link-angles"\n')
    with pytest.raises(geoswim.RigError, match="shape_modle"):
        geoswim.Rig.from_toml(bad)
    assert issubclass(geoswim.RigError, geoswim.GeoswimError)


# ------------------------------------------------------------------------- errors


def test_missing_file_is_file_not_found(tmp_path: Path) -> None:
    missing = tmp_path / "nope.mcap"
    for call in (geoswim.read_log, geoswim.read_recording, geoswim.load_trial, geoswim.Rig.from_toml):
        with pytest.raises(FileNotFoundError) as info:
            call(missing)  # type: ignore[operator]
        assert info.value.filename == str(missing)


def test_truncated_mcap_is_log_error_naming_the_byte(tmp_path: Path, synth_log: geoswim.SynthResult) -> None:
    assert synth_log.path is not None
    data = Path(synth_log.path).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(geoswim.LogError, match="byte"):
        geoswim.read_log(cut)
    not_mcap = tmp_path / "x.csv"
    not_mcap.write_text("hello,world\n1,2\n")
    with pytest.raises(geoswim.LogError):
        geoswim.read_recording(not_mcap)
    with pytest.raises(geoswim.ConfigError, match="units"):
        geoswim.read_recording(MOTIVE_121, units="furlong")
    with pytest.raises(geoswim.ConfigError, match="format"):
        geoswim.read_recording(MOTIVE_121, format="bvh")


def test_convert_errors(tmp_path: Path, synth_log: geoswim.SynthResult) -> None:
    assert synth_log.path is not None
    with pytest.raises(geoswim.LogError, match="no marker channel"):
        geoswim.convert(REAL / "mcap" / "rosbag2__talker.mcap", tmp_path / "o.mcap")
    with pytest.raises(geoswim.RigError, match="a3:0"):
        geoswim.convert(synth_log.path, tmp_path / "o.mcap", rig=geoswim.Rig.piecewise_default(3, 0.2))
    with pytest.raises(geoswim.ConfigError, match="up"):
        geoswim.convert(MOTIVE_121, tmp_path / "o.mcap", up="w")
    copy = tmp_path / "copy.csv"
    shutil.copy(MOTIVE_121, copy)
    geoswim.convert(copy, tmp_path / "ok.mcap")
    assert geoswim.read_log(tmp_path / "ok.mcap").markers is not None
