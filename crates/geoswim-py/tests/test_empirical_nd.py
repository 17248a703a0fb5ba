"""``geoswim.empirical`` on recordings of m != 2 shape variables (issue 18): the four-link chain
(examples/systems/four_link.toml, m = 3) filmed by ``geoswim.synth`` on volume-filling Fourier
gaits. The fit recovers the model's A (the truth the logs were generated from) within its own
standard errors, its numbers are ``geoswim empirical``'s (``empirical.json`` key for key,
``empirical.npz`` bit for bit) for the kNN and the smooth estimator, and bad settings fail
naming the dimension."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any, List

import numpy as np
import pytest

import geoswim
from conftest import REPO, CliRunner, assert_same_json

FOUR_LINK = REPO / "examples" / "systems" / "four_link.toml"
RIG = REPO / "examples" / "rigs" / "four_link.toml"

# harmonics 3 ... 11 spread over the three joints, one permutation of the rows per log (the
# gaits of crates/geoswim-cli/tests/it/empirical_nd.rs)
_COS = [(2, 0.5), (10, 0.3), (6, 0.4)]
_SIN = [(7, 0.3), (4, 0.5), (3, 0.3)]
_PERMS = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]


def _gait(k: int) -> geoswim.Gait:
    cos = np.zeros((3, 11))
    sin = np.zeros((3, 11))
    for row, src in enumerate(_PERMS[k]):
        cos[row, _COS[src][0]] = _COS[src][1]
        sin[row, _SIN[src][0]] = _SIN[src][1]
    return geoswim.Gait.fourier([0.0, 0.0, 0.0], cos.tolist(), sin.tolist())


@pytest.fixture(scope="module")
def four_link() -> geoswim.System:
    return geoswim.System.from_toml(FOUR_LINK)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory, four_link: geoswim.System) -> List[Path]:
    d = tmp_path_factory.mktemp("empirical_nd")
    rig = geoswim.Rig.from_toml(RIG)
    out = []
    for k in range(6):
        path = d / f"log{k}.mcap"
        geoswim.synth(four_link, _gait(k), rig=rig, period=120.0, periods=1.0, noise_mm=0.1,
                      seed=10 + k, out=path)
        out.append(path)
    return out


@pytest.fixture(scope="module")
def knn(logs: List[Path]) -> geoswim.EmpiricalResultNd:
    r = geoswim.empirical(logs, grid=5, rcond=0.5, method="knn")
    assert isinstance(r, geoswim.EmpiricalResultNd)
    return r


def _truth(system: geoswim.System, alpha: Any) -> Any:
    return np.stack([system.connection(a) for a in alpha])


def test_knn_recovers_the_four_link_chains_connection(four_link: geoswim.System,
                                                      knn: geoswim.EmpiricalResultNd) -> None:
    assert knn.shape_variables == 3 and knn.estimator == "knn"
    assert knn.A.shape == (5, 5, 5, 3, 3) and knn.alpha.shape == (125, 3)
    assert knn.ccf.shape == (5, 5, 5, 3, 3) and knn.ccf_pairs.tolist() == [[1, 2], [1, 3], [2, 3]]
    assert [a.shape for a in knn.axes] == [(5,)] * 3
    # the nodes are the axes' product, C order
    mesh = np.stack(np.meshgrid(*knn.axes, indexing="ij"), axis=-1).reshape(-1, 3)
    assert np.array_equal(mesh, knn.alpha)
    sup = knn.supported.reshape(-1)
    assert sup.sum() >= 10, knn
    assert set(knn.support.reshape(-1)[sup]) == {"supported"}
    assert np.all(np.isnan(knn.A.reshape(125, 3, 3)[~sup]))
    # against the model the logs were generated from
    a = knn.A.reshape(125, 3, 3)[sup]
    se = knn.stderr.reshape(125, 3, 3)[sup]
    truth = _truth(four_link, knn.alpha[sup])
    err = np.abs(a - truth)
    assert err.max() < 0.5 * np.sqrt(np.mean(truth**2)), (err.max(), np.sqrt(np.mean(truth**2)))
    # the 3-D kNN's standard errors are too small by ~1.9 (docs/empirical.md): a floor only
    assert np.mean(err <= 2 * se) > 0.5
    assert knn.to_dict()["settings"]["k_min"] == 12


def test_smooth_recovers_the_connection_within_its_standard_errors(
    four_link: geoswim.System, logs: List[Path]
) -> None:
    r = geoswim.empirical(logs, grid=5, method="smooth")
    assert isinstance(r, geoswim.EmpiricalResultNd) and r.estimator == "smooth"
    assert r.gradient.shape == (5, 5, 5, 3, 3, 3)
    sup = r.supported.reshape(-1)
    assert sup.sum() >= 10
    a = r.A.reshape(125, 3, 3)[sup]
    se = r.stderr.reshape(125, 3, 3)[sup]
    truth = _truth(four_link, r.alpha[sup])
    err = np.abs(a - truth)
    assert err.max() < 0.5 * np.sqrt(np.mean(truth**2))
    assert np.mean(err <= 2 * se) >= 0.9
    d = r.to_dict()
    assert d["cost_of_dimension"]["smooth_unknowns"] == 4608 and d["smooth"]["segments"] == 5
    # pickles
    back = pickle.loads(pickle.dumps(r))
    assert isinstance(back, geoswim.EmpiricalResultNd)
    assert np.array_equal(back.A, r.A, equal_nan=True) and back.to_dict() == d


@pytest.mark.parametrize("method", ["knn", "smooth"])
def test_python_equals_cli(tmp_path: Path, geoswim_cli: CliRunner, logs: List[Path], method: str) -> None:
    out = tmp_path / method
    cli = geoswim_cli("empirical", "--data", *map(str, logs), "--method", method, "--grid", "5",
                      "--rcond", "0.5", "--range=-1.2,1.2", "--out", str(out), "--json")
    r = geoswim.empirical(logs, grid=5, rcond=0.5, method=method, range=(-1.2, 1.2))
    assert isinstance(r, geoswim.EmpiricalResultNd)
    assert cli.pop("files") == ["empirical.npz", "empirical.json"]
    d = json.loads(json.dumps(r.to_dict()))
    assert_same_json(d, cli)
    npz = np.load(out / "empirical.npz")
    arrays = r.arrays()
    assert set(arrays) == set(npz.files)
    for key in npz.files:
        assert arrays[key].shape == npz[key].shape, key
        assert np.array_equal(arrays[key], npz[key], equal_nan=True), key
    # the typed attributes are those arrays
    primary = "A" if method == "smooth" else "A_knn"
    assert np.array_equal(r.A, npz[primary], equal_nan=True)
    if method == "smooth":
        assert np.array_equal(r.gradient, npz["gradient"], equal_nan=True)
        assert np.array_equal(r.rcond, npz["rcond"], equal_nan=True)
    assert r.axes[0][0] == -1.2 and r.axes[2][-1] == 1.2


def test_bad_settings_name_the_dimension(logs: List[Path]) -> None:
    with pytest.raises(geoswim.ConfigError, match="has 3"):
        geoswim.empirical(logs[0], grid=5, method="window")
    with pytest.raises(geoswim.ConfigError, match="2 .lo, hi. pairs for 3 shape variables"):
        geoswim.empirical(logs[0], grid=5, range=((-1, 1), (-1, 1)))
    with pytest.raises(ValueError, match="range must be"):
        geoswim.empirical(logs[0], grid=5, range=(-1, 0, 1))
    with pytest.raises(geoswim.ConfigError, match="method takes"):
        geoswim.empirical(logs[0], grid=5, method="splines")
    with pytest.raises(geoswim.ConfigError, match="more than 1000000"):
        geoswim.empirical(logs[0], grid=101, method="knn")
    r = geoswim.empirical(logs[0], grid=3, method="knn")
    with pytest.raises(ValueError, match="3 shape variables"):
        r.predict([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])


def test_planar_results_take_the_m_d_range_forms(tmp_path: Path) -> None:
    two = tmp_path / "two.mcap"
    geoswim.synth(geoswim.System.preset("piecewise"), geoswim.Gait.circle(radius=1.0), periods=2.0,
                  out=two)
    # m = 2 with method="smooth" is the planar spline fit (test_empirical.py checks it)
    assert type(geoswim.empirical(two, grid=5, method="smooth")) is geoswim.EmpiricalResult
    # and the planar result is unchanged by the m-D range forms
    a = geoswim.empirical(two, grid=5, range=(-1.5, 1.5))
    b = geoswim.empirical(two, grid=5, range=((-1.5, 1.5), (-1.5, 1.5)))
    assert type(a) is geoswim.EmpiricalResult
    assert np.array_equal(a.A, b.A, equal_nan=True)
    with pytest.raises(geoswim.ConfigError, match="3 .lo, hi. pairs for 2"):
        geoswim.empirical(two, grid=5, range=((-1, 1),) * 3)


TWO_LINK = """version = 1
name = "two_link"
drag_ratio = 2.0
base_frame = "center"
[curvature]
type = "links"
lengths = [1, 1]
[grid]
range = [-3.0, 3.0]
"""

TWO_LINK_RIG = """version = 1
shape_model = "link-angles"
body_length_m = 0.4
[[actuators]]
name = "l1"
markers = ["l1:0", "l1:1"]
marker_s = [-0.4, -0.15]
[[actuators]]
name = "l2"
markers = ["l2:0", "l2:1"]
marker_s = [0.15, 0.4]
"""


def test_one_shape_variable(tmp_path: Path, geoswim_cli: CliRunner) -> None:
    """m = 1: a two-link chain (one joint) flapping with unequal strokes; A is 3 x 1 per node,
    no pairs, and it is the model's."""
    system = geoswim.System.from_toml_string(TWO_LINK)
    (tmp_path / "rig.toml").write_text(TWO_LINK_RIG)
    rig = geoswim.Rig.from_toml(tmp_path / "rig.toml")
    log = tmp_path / "flap.mcap"
    stroke = geoswim.Gait.fourier([0.2], [[1.0, 0.0]], [[0.0, 0.25]])
    geoswim.synth(system, stroke, rig=rig, period=4.0, periods=10.0, noise_mm=0.1, seed=3, out=log)
    r = geoswim.empirical(log, grid=9, method="knn")
    assert isinstance(r, geoswim.EmpiricalResultNd) and r.shape_variables == 1
    assert r.A.shape == (9, 3, 1) and r.ccf.shape == (9, 0, 3) and r.alpha2.size == 0
    sup = r.supported
    assert sup.sum() >= 5, r
    # the interior nodes (the end nodes of the samples' range see one-sided neighbourhoods,
    # where the thesis finds the worst errors too)
    inner = sup.copy()
    inner[[0, -1]] = False
    truth = _truth(system, r.alpha[inner])
    err = np.abs(r.A[inner] - truth)
    assert err.max() < 0.1 * np.sqrt(np.mean(truth**2)), (err.max(), np.sqrt(np.mean(truth**2)))
    cli = geoswim_cli("empirical", "--data", str(log), "--method", "knn", "--grid", "9",
                      "--out", str(tmp_path / "cli"), "--json")
    cli.pop("files")
    assert_same_json(json.loads(json.dumps(r.to_dict())), cli)
