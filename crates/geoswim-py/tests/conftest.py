"""Shared settings of the geoswim Python tests.

The tests import the *installed* wheel (scripts/test-python builds it and runs
pytest from the repository root, where the source package is not on sys.path).
"""

from __future__ import annotations

from hypothesis import settings

# No example database (it would write .hypothesis/ into the working directory),
# no deadline (the first call of a process is slower), a fixed example budget.
settings.register_profile("geoswim", database=None, deadline=None, max_examples=60)
settings.load_profile("geoswim")


import json  # noqa: E402
import os  # noqa: E402
import pathlib  # noqa: E402
import subprocess  # noqa: E402
from typing import Any, Callable  # noqa: E402

import pytest  # noqa: E402

CliRunner = Callable[..., Any]


@pytest.fixture(scope="session")
def geoswim_cli() -> CliRunner:
    """Runs the geoswim CLI binary named by ``GEOSWIM_BIN`` and returns its parsed
    ``--json`` output (scripts/test-python builds the binary and sets the variable).
    Skips the test when the variable is not set."""
    binary = os.environ.get("GEOSWIM_BIN")
    if not binary:
        pytest.skip(
            "GEOSWIM_BIN is not set: build the CLI (cargo build --release -p geoswim-cli) and "
            "export GEOSWIM_BIN=<target>/release/geoswim to run the Python == CLI checks"
        )
    if not os.access(binary, os.X_OK):
        pytest.fail(f"GEOSWIM_BIN={binary!r} is not an executable file")

    def run(*args: str) -> Any:
        done = subprocess.run([binary, *args], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"geoswim {' '.join(args)} failed:\n{done.stderr}"
        return json.loads(done.stdout)

    return run


@pytest.fixture(scope="session")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The folder written once per session by the full ``geoswim demo --out DIR`` of the
    binary named by ``GEOSWIM_BIN`` (skips when it is not set). Returns the folder
    (``index.html``, ``demo.json`` and everything they link)."""
    binary = os.environ.get("GEOSWIM_BIN")
    if not binary:
        pytest.skip("GEOSWIM_BIN is not set: build the CLI and export GEOSWIM_BIN to run the demo")
    if not os.access(binary, os.X_OK):
        pytest.fail(f"GEOSWIM_BIN={binary!r} is not an executable file")
    out = pathlib.Path(tmp_path_factory.mktemp("demo")) / "geoswim-demo"
    done = subprocess.run(
        [binary, "demo", "--out", str(out)], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, f"geoswim demo failed:\n{done.stderr}"
    assert (out / "index.html").is_file(), done.stderr
    return out
