"""geoswim.diagnose equals `geoswim diagnose --json` and finds a withheld elongation."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

import geoswim
from conftest import find_cli, unavailable


def _logs(tmp_path: Path) -> list[Path]:
    truth = geoswim.System.preset("piecewise", elongation="quadratic:0.04")
    paths = []
    for i, (gait, period, periods) in enumerate(
        [
            (geoswim.Gait.lawnmower((-4.0, -4.0), (4.0, 4.0), 9), 16.0, 1.0),
            (geoswim.Gait.circle(2.5), 1.0, 6.0),
        ]
    ):
        p = tmp_path / f"log{i}.mcap"
        geoswim.synth(truth, gait, period=period, periods=periods, noise_mm=0.3, seed=5 + i, out=p)
        paths.append(p)
    return paths


def test_diagnose_finds_the_withheld_elongation_and_matches_the_cli(tmp_path: Path) -> None:
    paths = _logs(tmp_path)
    nominal = geoswim.System.preset("piecewise")
    d = geoswim.diagnose(nominal, paths)
    assert d.effect == "elongation"
    assert d.parameters["kind"] == "quadratic"
    assert abs(d.parameters["b"] - 0.04) < 0.006
    assert d.to_dict()["gap"]["shrink"] == d.gap["shrink"] == d.shrink
    # The typed estimates (read from the native report, not its JSON) are the flat keys.
    (b,) = [e for e in d.estimates if e.name == "b"]
    assert isinstance(b, geoswim.ParameterEstimate)
    assert b.value == d.parameters["b"]
    assert list(b.ci95) == d.parameters["b_ci95"]
    assert b.ci95[0] <= b.value <= b.ci95[1]
    assert b.stderr == d.parameters["b_stderr"] and b.stderr > 0
    assert b.source == d.parameters["b_source"] in ("direct", "dynamic")
    assert b.at_bound is d.parameters["b_at_bound"] is False
    assert b.folds == d.parameters["b_folds"] and len(b.folds) == 2
    assert b.direct is not None and list(b.direct) == [d.parameters["b_direct"]["value"], d.parameters["b_direct"]["stderr"]]
    assert b.agreement_z == d.parameters["b_agreement_z"]
    assert d._inner is not None and d._inner.elongation_kind() == d.parameters["kind"]
    exe = find_cli()
    if exe is None:
        unavailable("no geoswim CLI (GEOSWIM_BIN or a cargo build) to compare with")
    assert exe is not None
    out = subprocess.run(
        [exe, "diagnose", "--system", "piecewise", "--data", *map(str, paths), "--out", str(tmp_path / "d"), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    cli = json.loads(out.stdout)
    assert cli == d.to_dict()
    # The report from Python is the CLI's, file for file and byte for byte.
    written = d.write_report(tmp_path / "py")
    cli_files = sorted(p.name for p in (tmp_path / "d").iterdir())
    assert written == cli_files
    assert {"diagnosis.json", "report.html", "velocity_1.csv", "velocity_1.png", "where_connection.svg"} <= set(written)
    for name in cli_files:
        ours, theirs = (tmp_path / "py" / name).read_bytes(), (tmp_path / "d" / name).read_bytes()
        assert ours == theirs, f"{name} differs between Python and the CLI"
    html = (tmp_path / "py" / "report.html").read_text()
    assert "elongation" in html and "<svg" in html


def test_write_report_needs_a_computed_diagnosis_and_names_a_bad_directory(tmp_path: Path) -> None:
    d = geoswim.diagnose(geoswim.System.preset("piecewise"), _logs(tmp_path))
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    with pytest.raises(OSError, match="a-file"):
        d.write_report(blocker / "out")
    hand_made = geoswim.Diagnosis(
        effect="none", parameters={}, confidence=1.0, ranking=[], where={}, gap={}, report={}
    )
    with pytest.raises(ValueError, match="geoswim.diagnose"):
        hand_made.write_report(tmp_path / "x")


def test_diagnose_errors_are_mapped(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        geoswim.diagnose(geoswim.System.preset("piecewise"), [tmp_path / "missing.mcap"])
    with pytest.raises(ValueError):
        geoswim.diagnose(geoswim.System.preset("piecewise"), [])
