"""geoswim.empirical / load_trial == geoswim empirical (empirical.npz, bit for bit)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import geoswim
from conftest import assert_same_json

NPZ_KEYS = ["alpha1", "alpha2", "A", "supported", "k", "radius", "rcond", "stderr",
            "residual_rms", "gradient", "ccf"]


@pytest.fixture(scope="module")
def lawnmower(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("emp") / "lawnmower.mcap"
    geoswim.synth(
        geoswim.System.preset("piecewise"),
        geoswim.Gait.lawnmower((-3.0, -3.0), (3.0, 3.0), 9),
        period=20.0, periods=1.0, rate=120.0, noise_mm=0.1, seed=2, out=out,
    )
    return out


@pytest.fixture(scope="module")
def fit(lawnmower: Path) -> geoswim.EmpiricalResult:
    return geoswim.empirical([lawnmower], grid=9)


def test_empirical_equals_cli_npz(tmp_path: Path, geoswim_cli: Any, lawnmower: Path,
                                  fit: geoswim.EmpiricalResult) -> None:
    # the CLI's default is the smooth fit; Python's empirical() is the kNN
    summary = geoswim_cli("empirical", "--method", "knn", "--data", str(lawnmower),
                          "--grid", "9", "--out", str(tmp_path / "cli"), "--json")
    npz = np.load(tmp_path / "cli" / "empirical.npz")
    arrays = fit.arrays()
    for key in NPZ_KEYS:
        assert np.array_equal(np.asarray(arrays[key], dtype=npz[key].dtype), npz[key],
                              equal_nan=True), key
        assert arrays[key].shape == npz[key].shape, key
    assert fit.supported.sum() > 0
    d = fit.to_dict()
    summary.pop("files")
    assert json.loads(json.dumps(d)) == summary


def test_smooth_equals_the_cli_default_and_covers_the_model(
        tmp_path: Path, geoswim_cli: Any, lawnmower: Path, fit: geoswim.EmpiricalResult) -> None:
    # the CLI's default estimator is the spline fit: its empirical.npz arrays, bit for bit
    summary = geoswim_cli("empirical", "--data", str(lawnmower), "--grid", "9",
                          "--out", str(tmp_path / "cli"), "--json")
    assert summary["estimator"] == "smooth"
    npz = np.load(tmp_path / "cli" / "empirical.npz")
    smooth = geoswim.empirical([lawnmower], grid=9, method="smooth")
    assert smooth.estimator == "smooth" and smooth.to_dict()["estimator"] == "smooth"
    for key in NPZ_KEYS:
        assert np.array_equal(np.asarray(smooth.arrays()[key], dtype=npz[key].dtype), npz[key],
                              equal_nan=True), key
    # a different estimate from the kNN's ...
    assert not np.array_equal(smooth.A, fit.A, equal_nan=True)
    # ... and, the log being synthesised from the nominal piecewise model (A_model is the
    # truth), one that meets docs/empirical.md's accuracy bar: median error <= 5 % of the row's
    # largest |A| on supported nodes. (Its standard errors are sampling errors only: at 0.1 mm
    # noise they are far below the extraction's systematic part, so coverage is checked on the
    # independent logs, in Rust.)
    s = geoswim.System.preset("piecewise")
    both = smooth.supported & fit.supported
    assert both.sum() >= 20

    def median_error(r: geoswim.EmpiricalResult) -> Any:
        errors = []
        for i, j in zip(*np.nonzero(both)):
            model = s.connection([r.alpha1[i], r.alpha2[j]])
            errors.append(np.abs(r.A[i, j] - model) / np.abs(model).max(axis=1, keepdims=True))
        return np.median(errors, axis=0)

    assert (median_error(smooth) <= 0.05).all(), median_error(smooth)
    back = pickle.loads(pickle.dumps(smooth))
    assert back.estimator == "smooth"
    assert np.array_equal(back.A, smooth.A, equal_nan=True)


def test_smooth_summary_with_a_model_equals_the_cli_json(
        tmp_path: Path, geoswim_cli: Any, lawnmower: Path) -> None:
    # the CLI's default run with a model: empirical.json (without files) is the library's
    # EmpiricalSummary, which Python returns serialised from the same struct
    cli = geoswim_cli("empirical", "--data", str(lawnmower), "--grid", "9", "--system",
                      "piecewise", "--out", str(tmp_path / "cli"), "--json")
    cli.pop("files")
    model = geoswim.System.preset("piecewise")
    r = geoswim.empirical([lawnmower], grid=9, method="smooth", system=model)
    for key in ["smooth", "knn", "optimal", "model_comparison", "model_comparison_knn",
                "model_comparison_optimal"]:
        assert key in r.summary, key
    assert_same_json(json.loads(json.dumps(r.to_dict())), cli)
    # the comparison, recomputed here from the arrays and the model's A at the nodes:
    # e = A - A_model on supported nodes; median of |e| / (row max of |A_model| over all
    # nodes) per row (upper median), and the fraction of entries with |e| <= 2 se
    truth = np.array([[model.connection((a1, a2)) for a2 in r.alpha2] for a1 in r.alpha1])
    row_max = np.abs(truth).max(axis=(0, 1, 3))
    e = np.abs(r.A - truth)[r.supported]  # (supported nodes, 3, 2)
    se = r.stderr[r.supported]
    c = r.summary["model_comparison"]
    for row in range(3):
        rel = np.sort((e[:, row, :] / row_max[row]).ravel())
        assert c["median_error_relative_to_row_max"][row] == pytest.approx(
            rel[rel.size // 2], rel=1e-12)
        inside = np.mean(e[:, row, :] <= 2.0 * se[:, row, :])
        assert c["coverage_2se"][row] == pytest.approx(inside, rel=1e-12)
    assert c["max_error"] == pytest.approx(e.max(), rel=1e-12)
    assert c["max_abs_A_model"] == pytest.approx(np.abs(truth).max(), rel=1e-12)
    # the data's optimal coordinates: as many nodes inside as the opt_inside array of the npz
    npz = np.load(tmp_path / "cli" / "empirical.npz")
    assert r.summary["optimal"]["nodes_inside"] == int(npz["opt_inside"].sum())
    # pickling keeps the summary
    assert pickle.loads(pickle.dumps(r)).to_dict() == r.to_dict()


def test_empirical_options_equal_cli(tmp_path: Path, geoswim_cli: Any, lawnmower: Path) -> None:
    geoswim_cli("empirical", "--data", str(lawnmower), "--grid", "7", "--range", "-2,2,-2.5,2.5",
                "--rcond", "0.5", "--k-min", "8", "--method", "window", "--system", "piecewise",
                "--out", str(tmp_path / "cli"), "--json")
    npz = np.load(tmp_path / "cli" / "empirical.npz")
    r = geoswim.empirical(lawnmower, grid=7, range=((-2, 2), (-2.5, 2.5)), rcond=0.5, k_min=8,
                          method="window", base_frame="center")
    for key in NPZ_KEYS:
        assert np.array_equal(np.asarray(r.arrays()[key], dtype=npz[key].dtype), npz[key],
                              equal_nan=True), key


def test_log_objects_equal_paths(lawnmower: Path, fit: geoswim.EmpiricalResult) -> None:
    log = geoswim.read_log(lawnmower)
    r = geoswim.empirical([log], grid=9)
    for key in NPZ_KEYS:
        assert np.array_equal(r.arrays()[key], fit.arrays()[key], equal_nan=True), key
    t1 = geoswim.load_trial(lawnmower)
    t2 = geoswim.load_trial(log)
    assert np.array_equal(t1.alpha, t2.alpha, equal_nan=True)
    assert np.array_equal(t1.body_velocity, t2.body_velocity, equal_nan=True)


def test_trial_arrays(lawnmower: Path) -> None:
    t = geoswim.load_trial(lawnmower)
    n = len(t)
    assert n == 2401
    assert t.alpha.shape == (n, 2) and t.alpha_dot.shape == (n, 2)
    assert t.pose.shape == (n, 3) and t.body_velocity.shape == (n, 3)
    assert t.stretch.shape == (n, 2) and t.quality.dtype == np.uint8
    assert np.array_equal(t.xi[:, :2], t.body_velocity[:, :2] / t.body_length_m)
    assert t.usable.sum() > 0.9 * n and not t.usable[0]  # smoother edge
    # the measured shape follows the lawnmower within its square
    assert np.nanmax(np.abs(t.alpha)) < 3.3
    com = geoswim.load_trial(lawnmower, base_frame="com-mean")
    assert not np.array_equal(com.pose, t.pose)
    with pytest.raises(geoswim.ConfigError):
        geoswim.load_trial(lawnmower, base_frame="belly")


def test_empirical_recovers_the_model(fit: geoswim.EmpiricalResult) -> None:
    s = geoswim.System.preset("piecewise")
    i, j = 4, 4
    assert fit.supported[i, j]
    model = s.connection([fit.alpha1[i], fit.alpha2[j]])
    assert np.allclose(fit.A[i, j], model, atol=0.1 * np.abs(model).max())
    assert fit.k.dtype == np.int64 and fit.support[i, j] == "supported"


def test_pickle_and_predict(fit: geoswim.EmpiricalResult) -> None:
    back = pickle.loads(pickle.dumps(fit))
    for key in NPZ_KEYS:
        assert np.array_equal(back.arrays()[key], fit.arrays()[key], equal_nan=True), key
    alpha = np.array([[0.3, -0.2], [1.0, 1.0], [50.0, 0.0]])
    dot = np.array([[1.0, 0.5], [-0.3, 0.2], [1.0, 1.0]])
    p = fit.predict(alpha, dot)
    assert p.shape == (3, 3)
    assert np.array_equal(p, back.predict(alpha, dot), equal_nan=True)
    assert np.isnan(p[2]).all()  # outside the grid
    a = fit.connection_at(alpha[0])
    assert a.shape == (3, 2)
    assert np.allclose(p[0], -a @ dot[0], rtol=0, atol=1e-14)
    assert fit.predict(np.zeros((4, 5, 2)), np.ones(2)).shape == (4, 5, 3)
    with pytest.raises(ValueError):
        fit.predict([0.0, 0.0, 0.0], [1.0, 1.0])


@given(
    a1=st.floats(-2.5, 2.5), a2=st.floats(-2.5, 2.5),
    d=st.lists(st.floats(-5, 5), min_size=4, max_size=4), c=st.floats(-3, 3),
)
def test_predict_is_linear_in_alpha_dot(fit: geoswim.EmpiricalResult, a1: float, a2: float,
                                        d: list[float], c: float) -> None:
    alpha = np.array([a1, a2])
    u, v = np.array(d[:2]), np.array(d[2:])
    pu, pv, puv = fit.predict(alpha, u), fit.predict(alpha, v), fit.predict(alpha, c * u + v)
    if np.isnan(pu).any():
        assert np.isnan(pv).all() and np.isnan(puv).all()
        return
    scale = 1.0 + np.abs(pu).max() * (1 + abs(c)) + np.abs(pv).max()
    assert np.allclose(puv, c * pu + pv, rtol=0, atol=1e-12 * scale)
    assert np.array_equal(fit.predict(alpha, np.zeros(2)), np.zeros(3))


def test_empirical_errors(tmp_path: Path, lawnmower: Path) -> None:
    motive = Path(__file__).resolve().parents[3] / "tests/fixtures/real/motive_csv"
    take = motive / "hmv-s16_sample_optitrack_take_fmt1.21.csv"
    with pytest.raises(geoswim.RigError, match="geoswim.rig"):
        geoswim.load_trial(take)
    # The take's labels are not the rig's, so identities are rebuilt from the rig's
    # distances; none of its markers is spaced like a 0.2 m two-actuator snake.
    with pytest.raises(geoswim.DataError, match="hmv-s16_sample_optitrack_take_fmt1.21.csv.*spaced like the rig"):
        geoswim.load_trial(take, rig=geoswim.Rig.piecewise_default(2, 0.2))
    with pytest.raises(geoswim.ConfigError, match="rcond"):
        geoswim.empirical(lawnmower, rcond=1.5)
    with pytest.raises(geoswim.ConfigError, match="method"):
        geoswim.empirical(lawnmower, method="kde")
    with pytest.raises(FileNotFoundError):
        geoswim.empirical([tmp_path / "missing.mcap"])


def test_lenient_reads_a_motive_time_glitch() -> None:
    """``lenient=True`` is ``--lenient`` on load_trial, empirical and diagnose: a Motive CSV whose
    time column disagrees with frame / rate (line 11) is refused with a message naming the
    keyword (not the CLI flag), and read with it (the next error is about the rig, not the time)."""
    bad = (Path(__file__).resolve().parents[2]
           / "geoswim-datadriven/tests/fixtures/import/motive_bad_time.csv")
    rig = geoswim.Rig.piecewise_default(2, 0.2)
    system = geoswim.System.preset("piecewise")
    calls = [
        lambda **kw: geoswim.load_trial(bad, rig=rig, **kw),
        lambda **kw: geoswim.empirical([bad], rig=rig, **kw),
        lambda **kw: geoswim.diagnose(system, [bad], rig=rig, **kw),
    ]
    for call in calls:
        with pytest.raises(geoswim.LogError, match=r"line 11.*0\.5 ms.*lenient=True") as strict:
            call()
        assert "--lenient" not in str(strict.value)
        with pytest.raises(geoswim.GeoswimError) as lenient:
            call(lenient=True)
        assert not isinstance(lenient.value, geoswim.LogError), lenient.value
        assert "0.5 ms" not in str(lenient.value)
