"""examples/python_quickstart.py runs end to end and saves its figure."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "python_quickstart.py"


def test_quickstart_runs_and_saves_a_png(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    assert EXAMPLE.is_file(), EXAMPLE
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), str(tmp_path)], capture_output=True, text=True, timeout=600, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    png = tmp_path / "quickstart.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "optimal gait" in done.stdout


def test_quickstart_plots_minus_a_as_the_cli_does() -> None:
    """`geoswim connection` draws -A (xi = -A alpha_dot); the quickstart's quiver must too."""
    text = EXAMPLE.read_text(encoding="utf-8")
    assert "-grid.A[:, :, 0, 0], -grid.A[:, :, 0, 1]" in text
