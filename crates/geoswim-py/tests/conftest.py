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


REPO = pathlib.Path(__file__).resolve().parents[3]


def in_ci() -> bool:
    """True under ``CI=true`` (``.ci/run`` exports it): there a test that cannot run fails."""
    return os.environ.get("CI") == "true"


def unavailable(why: str) -> None:
    """Skips the calling test with ``why``, or fails it under ``CI=true``."""
    if in_ci():
        pytest.fail(f"{why} (CI=true: this test must run)")
    pytest.skip(why)


def find_cli() -> str | None:
    """The geoswim CLI binary: ``GEOSWIM_BIN`` (scripts/test-python sets it), else the
    newest of ``<target>/release/geoswim`` and ``<target>/debug/geoswim`` of this checkout
    (``<target>`` = ``CARGO_TARGET_DIR`` or ``target/``), so that a plain ``pytest`` after a
    ``cargo build`` runs the Python == CLI checks instead of skipping them."""
    binary = os.environ.get("GEOSWIM_BIN")
    if binary:
        if not os.access(binary, os.X_OK):
            pytest.fail(f"GEOSWIM_BIN={binary!r} is not an executable file")
        return binary
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    found = [p for p in (target / "release" / "geoswim", target / "debug" / "geoswim") if os.access(p, os.X_OK)]
    if not found:
        return None
    return str(max(found, key=lambda p: p.stat().st_mtime))


@pytest.fixture(scope="session")
def cli_binary() -> str:
    """Path of the geoswim CLI binary (:func:`find_cli`); skips the test when there is
    none (fails under ``CI=true``)."""
    binary = find_cli()
    if binary is None:
        unavailable(
            "no geoswim CLI: set GEOSWIM_BIN or build one (cargo build -p geoswim-cli) "
            "to run the Python == CLI checks"
        )
    assert binary is not None
    return binary


@pytest.fixture(scope="session")
def geoswim_cli(cli_binary: str) -> CliRunner:
    """Runs the geoswim CLI binary (:func:`find_cli`) and returns its parsed ``--json``
    output. Skips the test when there is no binary (fails under ``CI=true``)."""

    def run(*args: str) -> Any:
        done = subprocess.run([cli_binary, *args], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"geoswim {' '.join(args)} failed:\n{done.stderr}"
        return json.loads(done.stdout)

    return run


@pytest.fixture(scope="session")
def demo_dir(cli_binary: str, tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The folder written once per session by the full ``geoswim demo --out DIR`` of the
    CLI binary (:func:`find_cli`; skips without one, fails under ``CI=true``). Returns the
    folder (``index.html``, ``demo.json`` and everything they link)."""
    out = pathlib.Path(tmp_path_factory.mktemp("demo")) / "geoswim-demo"
    done = subprocess.run(
        [cli_binary, "demo", "--out", str(out)], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, f"geoswim demo failed:\n{done.stderr}"
    assert (out / "index.html").is_file(), done.stderr
    return out


# ------------------------------------------------------------------ skip accounting


def _skipped(config: pytest.Config) -> list[Any]:
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is None:
        return []
    return list(reporter.stats.get("skipped", []))


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """Prints how many tests were skipped, and why (so a skip is never silent)."""
    skipped = _skipped(config)
    terminalreporter.write_sep("-", f"geoswim: {len(skipped)} test(s) skipped")
    for rep in skipped:
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
        terminalreporter.write_line(f"  {rep.nodeid}: {reason}")
    if skipped and in_ci():
        terminalreporter.write_line("CI=true: a skipped test fails the run")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Under ``CI=true`` any skipped test fails the run (exit status 1)."""
    if in_ci() and _skipped(session.config) and session.exitstatus == 0:
        session.exitstatus = 1


# ------------------------------------------------------------------ JSON comparison


def assert_same_json(ours: Any, theirs: Any, *, rel: float = 0.0, abs_tol: float = 0.0, where: str = "$") -> None:
    """``ours`` and ``theirs`` (parsed JSON) have the same keys at every level, the same
    strings, booleans, nulls and list lengths, and numbers equal to ``rel`` / ``abs_tol``
    (both 0: exactly). The failure names the path of the first difference."""
    if isinstance(theirs, dict):
        assert isinstance(ours, dict), f"{where}: {type(ours).__name__}, not an object"
        assert set(ours) == set(theirs), (
            f"{where}: keys only in Python {sorted(set(ours) - set(theirs))}, "
            f"only in the CLI {sorted(set(theirs) - set(ours))}"
        )
        for k in theirs:
            assert_same_json(ours[k], theirs[k], rel=rel, abs_tol=abs_tol, where=f"{where}.{k}")
    elif isinstance(theirs, list):
        assert isinstance(ours, (list, tuple)), f"{where}: {type(ours).__name__}, not a list"
        assert len(ours) == len(theirs), f"{where}: {len(ours)} items, the CLI {len(theirs)}"
        for i, (a, b) in enumerate(zip(ours, theirs)):
            assert_same_json(a, b, rel=rel, abs_tol=abs_tol, where=f"{where}[{i}]")
    elif isinstance(theirs, bool) or theirs is None or isinstance(theirs, str):
        assert ours == theirs and type(ours) is type(theirs), f"{where}: {ours!r} != {theirs!r}"
    elif isinstance(theirs, (int, float)):
        assert isinstance(ours, (int, float)) and not isinstance(ours, bool), f"{where}: {ours!r}"
        if rel == 0.0 and abs_tol == 0.0:
            assert ours == theirs, f"{where}: {ours!r} != {theirs!r}"
        else:
            assert ours == pytest.approx(theirs, rel=rel, abs=abs_tol), f"{where}: {ours!r} vs {theirs!r}"
    else:
        raise AssertionError(f"{where}: unexpected JSON value {theirs!r}")
