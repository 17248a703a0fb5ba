"""OptimalCoordinates: the CLI's beta bit for bit, grids == points, the change of frame, errors."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import geoswim
from conftest import CliRunner


@pytest.fixture(scope="module")
def coords() -> geoswim.OptimalCoordinates:
    return geoswim.OptimalCoordinates(geoswim.System.preset("purcell"), nodes=11)


def test_nodal_beta_equals_the_cli(geoswim_cli: CliRunner, tmp_path: Path) -> None:
    summary = geoswim_cli(
        "coords", "--system", "serpenoid", "--coords-nodes", "9", "--coords-range", "-6,6",
        "--out", str(tmp_path), "--json",
    )
    oc = geoswim.OptimalCoordinates(geoswim.System.preset("serpenoid"), nodes=9, range=(-6.0, 6.0))
    npz = np.load(tmp_path / "coords.npz")
    assert np.array_equal(oc.nodal_beta(), npz["beta"])
    assert [list(r) for r in oc.domain] == summary["domain"]
    assert list(oc.reference) == summary["reference"]


def test_properties_and_shapes(coords: geoswim.OptimalCoordinates) -> None:
    assert coords.nodes == 11 and coords.system == geoswim.System.preset("purcell")
    assert coords.range == ((-2 * math.pi, 2 * math.pi),) * 2
    assert coords.reference == (0.0, 0.0)
    assert np.allclose(coords.beta([0.0, 0.0]), 0.0, atol=1e-14)
    assert coords.nodal_beta().shape == (11, 11, 3)
    assert coords.beta_jacobian([0.5, 0.5]).shape == (3, 2)
    assert coords.connection([0.5, 0.5]).shape == (3, 2)
    assert coords.ccf([0.5, 0.5]).shape == (3,)
    g = coords.grid(4, range=(-1.0, 1.0))
    assert g.alpha1.shape == (4, 4) and g.beta.shape == (4, 4, 3)
    assert g.A.shape == (4, 4, 3, 2) and g.ccf.shape == (4, 4, 3)
    assert set(g.to_dict()) == {"alpha1", "alpha2", "beta", "A", "ccf"}


def test_grid_values_are_the_point_values(coords: geoswim.OptimalCoordinates) -> None:
    g = coords.grid(5)
    for i, j in [(0, 0), (1, 3), (4, 4), (2, 2)]:
        a = (g.alpha1[i, j], g.alpha2[i, j])
        assert np.array_equal(g.beta[i, j], coords.beta(a))
        assert np.array_equal(g.A[i, j], coords.connection(a))
        assert np.array_equal(g.ccf[i, j], coords.ccf(a))


@settings(max_examples=25)
@given(a1=st.floats(min_value=-5.0, max_value=5.0), a2=st.floats(min_value=-5.0, max_value=5.0))
def test_connection_is_the_change_of_frame(coords: geoswim.OptimalCoordinates, a1: float, a2: float) -> None:
    """A_opt = Ad_{beta^-1} A - J_beta, Ad_{g^-1} for g = (x, y, th) in SE(2)."""
    x, y, th = coords.beta([a1, a2])
    c, s = math.cos(th), math.sin(th)
    ad_g = np.array([[c, -s, y], [s, c, -x], [0.0, 0.0, 1.0]])
    a = geoswim.System.preset("purcell").connection([a1, a2])
    expected = np.linalg.solve(ad_g, a) - coords.beta_jacobian([a1, a2])
    assert np.allclose(coords.connection([a1, a2]), expected, atol=1e-12)


def test_corrected_bvi_is_odd_under_reversal(coords: geoswim.OptimalCoordinates) -> None:
    g = geoswim.Gait.circle(1.0, center=(0.2, 0.1))
    assert np.allclose(coords.corrected_bvi(g), -coords.corrected_bvi(g.reversed()), atol=1e-12)


def test_pickle_rebuilds_the_same_coordinates(coords: geoswim.OptimalCoordinates) -> None:
    copy = pickle.loads(pickle.dumps(coords))
    assert np.array_equal(copy.nodal_beta(), coords.nodal_beta())
    assert copy.range == coords.range and copy.domain == coords.domain
    assert np.array_equal(copy.ccf([0.3, 0.4]), coords.ccf([0.3, 0.4]))


def test_errors(coords: geoswim.OptimalCoordinates) -> None:
    with pytest.raises(geoswim.ShapeError, match="outside"):
        coords.beta([100.0, 0.0])
    with pytest.raises(geoswim.ShapeError):
        coords.connection([0.0, 0.0, 0.0])
    with pytest.raises(geoswim.ShapeError):
        coords.ccf([[0.0, 0.0]])
    with pytest.raises(geoswim.ConfigError, match="nodes"):
        geoswim.OptimalCoordinates(geoswim.System.preset("purcell"), nodes=2)
    with pytest.raises(geoswim.ConfigError, match="range"):
        geoswim.OptimalCoordinates(geoswim.System.preset("purcell"), nodes=5, range=(1.0, -1.0))
    with pytest.raises(ValueError, match="range"):
        geoswim.OptimalCoordinates(geoswim.System.preset("purcell"), nodes=5, range=(1.0, 2.0, 3.0))
    links = geoswim.System.from_toml_string(
        'version = 1\nname = "four"\n[curvature]\ntype = "links"\nlengths = [1.0, 1.0, 1.0, 1.0]\n'
    )
    # m = 3 works (test_ndim.py checks the values); too many nodes, and the 2-D-only grid, say so
    cube = geoswim.OptimalCoordinates(links, nodes=5)
    assert cube.n_shapes == 3 and cube.nodal_beta().shape == (5, 5, 5, 3)
    with pytest.raises(geoswim.ConfigError, match="more than"):
        geoswim.OptimalCoordinates(links, nodes=101)
    with pytest.raises(ValueError, match="has 3"):
        cube.grid(5)
    with pytest.raises(ValueError, match="n >= 2"):
        coords.grid(1)
    with pytest.raises(AttributeError):
        coords.nodes = 3  # type: ignore[misc]
