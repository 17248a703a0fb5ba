"""Issue 13 items 3 and 5 in Python: the data's optimal coordinates with bootstrap standard
errors (``EmpiricalSystem.optimal_uncertainty``), equal to the arrays ``geoswim empirical``
writes, covering the true model's; and the held-out trajectory (``predict_holdout``) within
its interval (the gaps are tested in Rust: crates/geoswim-datadriven/tests/it/empirical_optimal.rs)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Tuple

import numpy as np
import pytest

import geoswim


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory, geoswim_cli: Any) -> Tuple[Path, Path, Any]:
    d = tmp_path_factory.mktemp("empunc")
    lm, circle = d / "lm.mcap", d / "circle.mcap"
    truth = geoswim.System.preset("piecewise")
    geoswim.synth(truth, geoswim.Gait.lawnmower((-4.0, -4.0), (4.0, 4.0), 17),
                  period=60.0, periods=1.0, rate=120.0, noise_mm=0.2, seed=3, out=lm)
    geoswim.synth(truth, geoswim.Gait.circle(2.5, center=(0.5, -0.5)),
                  period=4.0, periods=3.0, rate=120.0, noise_mm=0.2, seed=4, out=circle)
    summary = geoswim_cli("empirical", "--data", str(lm), "--grid", "13", "--system", "piecewise",
                          "--holdout", str(circle), "--out", str(d / "emp"), "--json")
    return d / "emp" / "empirical.npz", circle, summary


def test_optimal_uncertainty_equals_the_cli_and_covers_the_truth(run: Tuple[Path, Path, Any]) -> None:
    archive, _, summary = run
    es = geoswim.System.from_empirical(archive)
    o = es.optimal_uncertainty()
    with np.load(archive) as z:
        for key in ("A_opt", "A_opt_stderr", "ccf_opt", "ccf_opt_stderr", "beta_opt"):
            assert np.array_equal(o[key], z[key], equal_nan=True), key
        assert np.array_equal(o["inside"], z["opt_inside"])
        truth_a = z["A_opt_model"]
        truth_d = z["ccf_opt_model"]
    inside = o["inside"]
    assert inside.sum() == summary["optimal"]["nodes_inside"] > 9
    err = np.abs(o["A_opt"][inside] - truth_a[inside])
    cover = (err <= 2 * o["A_opt_stderr"][inside]).mean(axis=(0, 2))
    assert np.all(cover >= 0.9), cover
    cover_d = (np.abs(o["ccf_opt"][inside] - truth_d[inside])
               <= 2 * o["ccf_opt_stderr"][inside]).mean(axis=0)
    assert np.all(cover_d >= 0.9), cover_d
    assert np.all(np.isnan(o["A_opt"][~inside]))
    with pytest.raises(geoswim.GeoswimError):
        es.optimal_uncertainty(range=[(-9.0, 9.0), (-9.0, 9.0)])


def test_the_held_out_trajectory_is_within_its_interval(run: Tuple[Path, Path, Any]) -> None:
    archive, circle, summary = run
    es = geoswim.System.from_empirical(archive)
    p = es.predict_holdout(circle)
    s = p["summary"]
    assert s["runs"] == 1 and s["frames_predicted"] > 0.9 * s["frames"]
    assert min(s["trajectory_coverage_2sigma"]) >= 0.9, s
    assert min(summary["holdout"]["trajectory_coverage_2sigma"]) >= 0.9, summary["holdout"]
    n = len(p["time"])
    assert p["predicted_pose"].shape == (n, 3) and p["pose_sd"].shape == (n, 3)
    assert np.all(np.isnan(p["predicted_pose"][p["run"] < 0]))
    assert np.array_equal(p["predicted_pose"][np.argmax(p["run"] >= 0)],
                          p["measured_pose"][np.argmax(p["run"] >= 0)])
