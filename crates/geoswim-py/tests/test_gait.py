"""Gait: constructors, the dict layout of the CLI, sampling, reversal, pickling, errors."""

from __future__ import annotations

import math
import pickle
from typing import Any, Dict

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import geoswim

finite = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)
positive = st.floats(min_value=0.01, max_value=5.0)


def all_kinds() -> Dict[str, geoswim.Gait]:
    return {
        "circle": geoswim.Gait.circle(1.5, center=(0.3, -0.2)),
        "ellipse": geoswim.Gait.ellipse((2.0, 0.5), center=(1.0, 2.0), tilt=0.7),
        "fourier": geoswim.Gait.fourier([0.1, 0.2], [[1.0, 0.3], [0.0, -0.2]], [[0.0, 0.1], [1.0, 0.4]]),
        "polygon": geoswim.Gait.polygon([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]),
        "smooth-polygon": geoswim.Gait.polygon(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]), order=5),
        "ellipse-sweep": geoswim.Gait.ellipse_sweep((3.0, 1.0), (4.0, 0.5), loops=8, center=(0.5, -0.5)),
        "lawnmower": geoswim.Gait.lawnmower((-1.0, -1.0), (1.0, 1.0), lanes=5),
    }


def test_dict_layout_is_the_cli_json() -> None:
    """serde's layout of the core enum: a kebab-case "type" and the variant's fields."""
    g = all_kinds()
    assert g["circle"].to_dict() == {"type": "circle", "center": [0.3, -0.2], "radius": 1.5}
    assert g["ellipse"].to_dict() == {"type": "ellipse", "center": [1.0, 2.0], "axes": [2.0, 0.5], "tilt": 0.7}
    assert g["polygon"].to_dict() == {
        "type": "polygon",
        "points": [[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]],
        "order": None,
    }
    assert g["smooth-polygon"].to_dict()["order"] == 5
    assert g["ellipse-sweep"].to_dict() == {
        "type": "ellipse-sweep",
        "center": [0.5, -0.5],
        "axes": [3.0, 1.0],
        "diagonal_axes": [4.0, 0.5],
        "loops": 8,
    }
    assert g["fourier"].to_dict()["cos"] == [[1.0, 0.3], [0.0, -0.2]]
    assert g["lawnmower"].kind == "polygon"
    for name, gait in g.items():
        assert geoswim.Gait.from_dict(gait.to_dict()) == gait, name
        assert pickle.loads(pickle.dumps(gait)) == gait, name
        assert gait.dim == 2
        assert repr(gait).startswith("<geoswim.Gait")


@given(r=positive, c1=finite, c2=finite, t=st.floats(min_value=-3.0, max_value=3.0))
def test_circle_is_the_documented_path(r: float, c1: float, c2: float, t: float) -> None:
    """alpha = c + R (cos 2 pi t, sin 2 pi t), alpha_dot = 2 pi R (-sin, cos)."""
    a, d = geoswim.Gait.circle(r, center=(c1, c2)).sample(t)
    w = 2.0 * math.pi
    s, c = math.sin(w * t), math.cos(w * t)
    assert a.shape == (2,) and d.shape == (2,)
    assert a[0] == c1 + r * c and a[1] == c2 + r * s
    assert d[0] == -w * r * s and d[1] == w * r * c


@pytest.mark.parametrize("kind", sorted(all_kinds()))
def test_sample_shapes_and_rates(kind: str) -> None:
    gait = all_kinds()[kind]
    t = np.linspace(0.013, 0.987, 21)
    a, d = gait.sample(t)
    assert a.shape == (21, 2) and d.shape == (21, 2) and a.dtype == np.float64
    a2, _ = gait.sample(t.reshape(3, 7))
    assert a2.shape == (3, 7, 2) and np.array_equal(a2.reshape(21, 2), a)
    # each row is the scalar sample, and alpha_dot is the derivative of alpha
    for k in (0, 10, 20):
        assert np.array_equal(gait.sample(float(t[k]))[0], a[k])
    h = 1e-6
    fd = (gait.sample(t + h)[0] - gait.sample(t - h)[0]) / (2 * h)
    ok = np.all(np.isclose(fd, d, rtol=1e-5, atol=1e-5), axis=1)
    # an exact polyline has corners: a difference straddling a vertex may differ
    assert ok.all() if gait.to_dict().get("order", 1) is not None else ok.mean() > 0.8
    # periodic with period 1
    assert np.allclose(gait.sample(t + 1.0)[0], a, atol=1e-9)


@pytest.mark.parametrize("kind", ["circle", "ellipse", "fourier", "smooth-polygon"])
def test_reversed_runs_the_path_backwards(kind: str) -> None:
    gait = all_kinds()[kind]
    back = gait.reversed()
    assert back.kind == "fourier"
    t = np.linspace(0.0, 1.0, 17)
    assert np.allclose(back.sample(t)[0], gait.sample(-t)[0], atol=1e-12)
    assert np.allclose(back.reversed().sample(t)[0], gait.sample(t)[0], atol=1e-12)
    assert np.allclose(gait.to_fourier().sample(t)[0], gait.sample(t)[0], atol=1e-12)


@given(a=positive, b=positive, tilt=finite)
def test_pickle_and_dict_are_exact(a: float, b: float, tilt: float) -> None:
    g = geoswim.Gait.ellipse((a, b), center=(b, -a), tilt=tilt)
    assert pickle.loads(pickle.dumps(g)) == g
    assert geoswim.Gait.from_dict(g.to_dict()).to_dict() == g.to_dict()


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: geoswim.Gait.circle(float("nan")), "gait.radius"),
        (lambda: geoswim.Gait.circle(1.0, center=(0.0, float("inf"))), "gait.center"),
        (lambda: geoswim.Gait.polygon([[0.0, 0.0], [1.0, 1.0]]), "gait.points"),
        (lambda: geoswim.Gait.polygon([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]), "gait.points"),
        (lambda: geoswim.Gait.polygon([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], order=0), "gait.order"),
        (lambda: geoswim.Gait.ellipse_sweep((1.0, 1.0), (1.0, 1.0), loops=0), "gait.loops"),
        (lambda: geoswim.Gait.fourier([0.0, 0.0], [[1.0]], [[0.0], [1.0]]), "gait.cos"),
    ],
)
def test_invalid_parameters_are_config_errors(make: Any, field: str) -> None:
    with pytest.raises(geoswim.ConfigError, match=field.replace(".", r"\.")):
        make()


def test_bad_arrays_are_value_errors() -> None:
    with pytest.raises(ValueError, match="center"):
        geoswim.Gait.circle(1.0, center=(0.0, 1.0, 2.0))
    with pytest.raises(ValueError, match=r"shape \(k, 2\)"):
        geoswim.Gait.polygon([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="mean"):
        geoswim.Gait.fourier([[0.0]], [[1.0]], [[1.0]])
    with pytest.raises(ValueError, match="unknown gait type"):
        geoswim.Gait.from_dict({"type": "spiral"})
    with pytest.raises(ValueError, match="unknown field"):
        geoswim.Gait.from_dict({"type": "circle", "center": [0, 0], "radius": 1, "speed": 2})
    with pytest.raises(ValueError, match="needs"):
        geoswim.Gait.from_dict({"type": "circle", "center": [0, 0]})
    with pytest.raises(TypeError):
        geoswim.Gait()
    g = geoswim.Gait.circle(1.0)
    with pytest.raises(AttributeError):
        g.radius = 2.0  # type: ignore[attr-defined]
    with pytest.raises(TypeError):
        hash(g)


def test_three_shape_fourier_gait() -> None:
    g = geoswim.Gait.fourier(np.zeros(3), np.eye(3), np.zeros((3, 1)))
    assert g.dim == 3
    a, d = g.sample([0.0, 0.25])
    assert a.shape == (2, 3) and np.array_equal(a[0], [1.0, 1.0, 1.0])
