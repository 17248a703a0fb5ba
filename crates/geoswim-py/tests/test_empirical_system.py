"""geoswim.System.from_empirical: the empirical connection of ``geoswim empirical`` as a
data-defined system (docs/empirical.md); the same numbers as the CLI's ``--system
empirical.npz``, close to the true model inside the support, ShapeError outside."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import geoswim
from conftest import assert_same_json


@pytest.fixture(scope="module")
def archive(tmp_path_factory: pytest.TempPathFactory, geoswim_cli: Any) -> Path:
    d = tmp_path_factory.mktemp("empsys")
    log = d / "lm.mcap"
    geoswim.synth(
        geoswim.System.preset("piecewise"),
        geoswim.Gait.lawnmower((-4.0, -4.0), (4.0, 4.0), 17),
        period=60.0, periods=1.0, rate=120.0, noise_mm=0.2, seed=3, out=log,
    )
    geoswim_cli("empirical", "--data", str(log), "--grid", "21", "--out", str(d / "emp"), "--json")
    return d / "emp" / "empirical.npz"


@pytest.fixture(scope="module")
def es(archive: Path) -> geoswim.EmpiricalSystem:
    return geoswim.System.from_empirical(archive, metric="piecewise")


def test_connection_and_ccf_equal_the_cli_and_are_near_the_truth(
    es: geoswim.EmpiricalSystem, archive: Path, geoswim_cli: Any
) -> None:
    truth = geoswim.System.preset("piecewise")
    assert es.name.startswith("empirical") and es.n_shapes == 2
    assert "supported" in es.support
    (lo1, hi1), (lo2, hi2) = es.default_range
    mid = [0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)]
    for alpha in (mid, [mid[0] + 0.3 * (hi1 - lo1), mid[1] - 0.3 * (hi2 - lo2)]):
        cli = geoswim_cli("connection", "--system", str(archive), "--metric", "piecewise",
                          f"--at={alpha[0]!r},{alpha[1]!r}", "--json")
        A = es.connection(alpha)
        assert A.shape == (3, 2)
        assert np.array_equal(A, np.array(cli["local_connection"]))
        assert np.array_equal(es.ccf(alpha), np.array(cli["ccf"]))
        assert np.array_equal(es.connection_stderr(alpha), np.array(cli["local_connection_stderr"]))
        assert np.array_equal(es.ccf_stderr(alpha), np.array(cli["ccf_stderr"]))
        assert np.array_equal(es.metric(alpha), truth.metric(alpha))
        At = truth.connection(alpha)
        assert np.max(np.abs(A - At)) < 0.05 * np.max(np.abs(At))
        v = es.value(alpha)
        assert set(v) == {"A", "A_stderr", "ccf", "ccf_stderr"} and np.all(v["A_stderr"] > 0)
    # without a metric: the identity
    plain = geoswim.System.from_empirical(archive)
    assert np.array_equal(plain.metric([0.0, 0.0]), np.eye(2))
    assert plain.metric_system is None and es.metric_system == truth


def test_outside_the_support_is_a_shape_error_naming_shape_and_support(
    es: geoswim.EmpiricalSystem,
) -> None:
    (lo1, hi1), (lo2, hi2) = es.default_range
    assert not es.inside([9.0, 0.0]) and es.inside([0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)])
    with pytest.raises(geoswim.ShapeError, match=r"outside the support.*largest supported rectangle"):
        es.connection([9.0, 0.0])
    with pytest.raises(geoswim.ShapeError, match="9.0"):
        es.ccf([9.0, 0.0])
    with pytest.raises(geoswim.ShapeError):
        es.connection([0.0])
    with pytest.raises(geoswim.ShapeError):
        geoswim.OptimalCoordinates(es, 11, range=(-9.0, 9.0))


def test_grid_coords_simulate_and_optimize_run_on_the_data(
    es: geoswim.EmpiricalSystem, archive: Path, geoswim_cli: Any
) -> None:
    rect = es.default_range
    assert rect == es.supported_rectangle and rect[0][1] - rect[0][0] > 4.0
    g = es.connection_grid(5)
    assert g.A.shape == (5, 5, 3, 2) and np.all(np.isfinite(g.ccf))
    assert np.array_equal(g.A[2, 3], es.connection([g.alpha1[2, 3], g.alpha2[2, 3]]))
    oc = geoswim.OptimalCoordinates(es, 21)
    assert np.allclose(np.array(oc.domain), np.array(rect)) and oc.system is es
    center = (0.5 * (rect[0][0] + rect[0][1]), 0.5 * (rect[1][0] + rect[1][1]))
    radius = 0.3 * min(rect[0][1] - rect[0][0], rect[1][1] - rect[1][0])
    gait = geoswim.Gait.circle(radius=radius, center=center)
    r = geoswim.simulate(es, gait, coords=oc)
    assert r.system == es.name
    # the CLI's simulate on the archive: the same numbers
    cli = geoswim_cli("simulate", "--system", str(archive), "--metric", "piecewise",
                      "--gait", "circle", "--radius", repr(radius),
                      f"--center={center[0]!r},{center[1]!r}", "--coords-nodes", "21", "--json")
    assert np.allclose(r.displacement, cli["displacement"], rtol=0, atol=1e-12)
    assert r.cost == pytest.approx(cli["cost"], rel=1e-12)
    # every key, "support" included (Python reads the archive with numpy, the CLI with its own
    # reader: the same numbers to rounding)
    assert r.support == es.support == cli["support"]
    assert_same_json(r.to_dict(), cli, rel=1e-10, abs_tol=1e-12)
    # against the true model: the same displacement within a few percent
    t = geoswim.simulate(geoswim.System.preset("piecewise"), gait, coords_range=rect, coords_nodes=21)
    assert np.linalg.norm(r.displacement[:2] - t.displacement[:2]) < 0.05 * np.linalg.norm(t.displacement[:2])
    o = geoswim.optimize(es, "efficiency", "x", coords=oc, max_iterations=15)
    assert o.system == es.name and abs(o.efficiency.x) > 1e-3
    with pytest.raises(ValueError, match="another system"):
        geoswim.simulate(geoswim.System.from_empirical(archive), gait, coords=oc)


def test_pickles_and_bad_archives_raise_typed_errors(
    es: geoswim.EmpiricalSystem, archive: Path, tmp_path: Path
) -> None:
    copy = pickle.loads(pickle.dumps(es))
    assert np.array_equal(copy.connection([0.3, 0.2]), es.connection([0.3, 0.2]))
    with pytest.raises(FileNotFoundError):
        geoswim.System.from_empirical(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    with np.load(archive) as z:
        arrays = {k: z[k] for k in z.files if k != "smooth_coef"}
    np.savez(bad, **arrays)
    with pytest.raises(geoswim.ConfigError, match="smooth_coef"):
        geoswim.System.from_empirical(bad)
    text = tmp_path / "text.npz"
    text.write_text("not a zip")
    with pytest.raises(geoswim.ConfigError, match="text.npz"):
        geoswim.System.from_empirical(text)
    with pytest.raises(TypeError):
        geoswim.EmpiricalSystem()
