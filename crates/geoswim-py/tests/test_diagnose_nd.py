"""geoswim.diagnose in three shape variables: a four-link chain with a withheld drag ratio."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import geoswim
from conftest import REPO, find_cli, unavailable

SYSTEM = REPO / "examples" / "systems" / "four_link.toml"
RIG = REPO / "examples" / "rigs" / "four_link.toml"


def _logs(tmp_path: Path, drag_ratio: float) -> list[Path]:
    truth = geoswim.System.from_toml(SYSTEM, drag_ratio=drag_ratio)
    rig = geoswim.Rig.from_toml(RIG)
    gaits = [
        geoswim.Gait.fourier([0.0, 0.0, 0.0], [[0.8, 0.0], [0.0, 0.1], [-0.8, 0.0]], [[0.0, 0.1], [0.8, 0.0], [0.0, 0.0]]),
        geoswim.Gait.fourier([0.3, -0.2, 0.1], [[0.0, 0.15], [0.9, 0.0], [0.2, 0.0]], [[0.7, 0.0], [0.0, 0.0], [-0.6, 0.1]]),
    ]
    paths = []
    for i, gait in enumerate(gaits):
        p = tmp_path / f"chain{i}.mcap"
        geoswim.synth(truth, gait, rig=rig, period=2.0, periods=6.0, rate=100.0, noise_mm=0.3, seed=7 + i, out=p)
        paths.append(p)
    return paths


def test_diagnose_names_a_withheld_drag_ratio_in_three_shape_variables(tmp_path: Path) -> None:
    paths = _logs(tmp_path, 3.0)
    nominal = geoswim.System.from_toml(SYSTEM)
    d = geoswim.diagnose(nominal, paths)
    assert d.effect == "drag-ratio", d.report["why"]
    assert abs(d.parameters["r"] - 3.0) < 0.09
    nd = d.where["nd"]
    assert nd["shape_variables"] == 3 and nd["nodes_per_axis"] ** 3 == d.where["cells"]
    assert [p["pair"] for p in d.where["projections"]] == [[1, 2], [1, 3], [2, 3]]
    assert all(len(c) == 4 for c in d.where["shape_cells"])
    written = d.write_report(tmp_path / "py")
    assert {"report.html", "where_connection.svg", "where_connection_1_3.svg", "where_ccf_2_3.png"} <= set(written)
    html = (tmp_path / "py" / "report.html").read_text()
    assert "<th>α₃</th>" in html and "drag-ratio" in html
    exe = find_cli()
    if exe is None:
        unavailable("no geoswim CLI (GEOSWIM_BIN or a cargo build) to compare with")
    assert exe is not None
    out = subprocess.run(
        [exe, "diagnose", "--system", str(SYSTEM), "--data", *map(str, paths), "--out", str(tmp_path / "d"), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    assert json.loads(out.stdout) == d.to_dict()
    for name in written:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "d" / name).read_bytes(), name
