"""System: closed forms, reference values, symmetries, overrides, pickling, stubs."""

from __future__ import annotations

import ast
import inspect
import os
import pickle
import sys
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import geoswim
from geoswim import _geoswim

TWO_PI = 2.0 * np.pi

# Purcell swimmer, A(0.5, -0.3): rows x, y, theta (reference program, 7 decimals; reproduced
# by the lumped-link model in crates/geoswim-core/tests/it/headline.rs, docs/references.md).
PURCELL_A_05_M03 = np.array(
    [
        [0.0309951, 0.0258181],
        [0.0499102, 0.0504971],
        [-0.2595984, 0.2683278],
    ]
)

LINKS4_TOML = """
version = 1
name = "four_links"
[curvature]
type = "links"
lengths = [1.0, 1.0, 1.0, 1.0]
"""


def shapes(lo: float, hi: float) -> st.SearchStrategy[Tuple[float, float]]:
    x = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    return st.tuples(x, x)


# ------------------------------------------------------------------ the package


@pytest.mark.skipif(
    os.environ.get("GEOSWIM_EXPECT_WHEEL") != "1",
    reason="only meaningful when run by scripts/test-python against the installed wheel",
)
def test_imported_from_the_installed_wheel() -> None:
    pkg = Path(geoswim.__file__).resolve().parent
    assert sys.prefix != sys.base_prefix, "not running inside a venv"
    assert pkg.is_relative_to(Path(sys.prefix).resolve()), pkg
    assert "site-packages" in pkg.parts
    assert Path(_geoswim.__file__).resolve().parent == pkg
    assert (pkg / "py.typed").is_file() and (pkg / "_geoswim.pyi").is_file()


def test_package_exports() -> None:
    assert geoswim.PRESETS == ("purcell", "serpenoid", "piecewise")
    assert isinstance(geoswim.__version__, str) and geoswim.__version__
    for name in geoswim.__all__:
        assert hasattr(geoswim, name), name


# ---------------------------------------------------------- closed forms, values


def test_purcell_closed_form_at_the_straight_shape() -> None:
    a = geoswim.System.preset("purcell").connection([0.0, 0.0])
    assert a.shape == (3, 2) and a.dtype == np.float64
    np.testing.assert_allclose(a[0], [0.0, 0.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(a[1], [1 / 18, 1 / 18], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a[2], [-7 / 27, 7 / 27], rtol=0, atol=1e-12)


def test_piecewise_closed_form_at_the_straight_shape() -> None:
    a = geoswim.System.preset("piecewise").connection([0.0, 0.0])
    np.testing.assert_allclose(a[0], [0.0, 0.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(a[1], [1 / 48, 1 / 48], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a[2], [-3 / 32, 3 / 32], rtol=0, atol=1e-12)


def test_purcell_reference_value() -> None:
    a = geoswim.System.preset("purcell").connection([0.5, -0.3])
    np.testing.assert_allclose(a, PURCELL_A_05_M03, rtol=0, atol=1e-7)


@pytest.mark.parametrize(
    "alpha",
    [
        [0.5, -0.3],
        (0.5, -0.3),
        np.array([0.5, -0.3]),
        np.array([0.5, 9.0, -0.3, 9.0])[::2],  # non-contiguous view
        np.array([[0.5], [-0.3]])[:, 0],
    ],
)
def test_any_float_array_like_is_accepted(alpha: Any) -> None:
    s = geoswim.System.preset("purcell")
    assert np.array_equal(s.connection(alpha), s.connection(np.array([0.5, -0.3])))


def test_integer_and_float32_shapes_are_converted_to_float64() -> None:
    s = geoswim.System.preset("piecewise")
    for alpha in (
        [1, 2],
        (1, 2),
        np.array([1, 2], dtype=np.int64),
        np.array([1, 2], dtype=np.int32),
        np.array([1.0, 2.0], dtype=np.float32),
    ):
        assert np.array_equal(s.connection(alpha), s.connection([1.0, 2.0]))
        assert np.array_equal(s.metric(alpha), s.metric([1.0, 2.0]))
        assert s.total_length(alpha) == s.total_length([1.0, 2.0])


def test_results_are_new_writable_arrays() -> None:
    s = geoswim.System.preset("purcell")
    a = s.connection([0.1, 0.2])
    a[:] = 0.0  # writable, and owned: the next call is unaffected
    assert np.any(s.connection([0.1, 0.2]) != 0.0)
    b = s.connection([0.1, 0.2])
    assert a.flags.c_contiguous and a.flags.writeable and not np.shares_memory(a, b)


# ----------------------------------------------------------------- properties


@pytest.mark.parametrize(("name", "window"), [("purcell", TWO_PI), ("serpenoid", 12.0), ("piecewise", 5.0)])
def test_preset_properties(name: str, window: float) -> None:
    s = geoswim.System.preset(name)
    assert s.name == name
    assert s.n_shapes == 2
    assert s.default_range == ((-window, window), (-window, window))
    assert repr(s) == f"<geoswim.System {name!r} (m = 2)>"


def test_links_system_with_three_shape_variables() -> None:
    s = geoswim.System.from_toml_string(LINKS4_TOML)
    assert (s.name, s.n_shapes) == ("four_links", 3)
    assert s.connection([0.1, 0.2, 0.3]).shape == (3, 3)
    assert s.metric([0.1, 0.2, 0.3]).shape == (3, 3)
    alpha = [0.4, -0.2, 0.3]
    d = s.ccf(alpha)
    assert d.shape == (3, 3)  # rows: pairs (0, 1), (0, 2), (1, 2); columns x, y, theta
    for row, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)]):
        np.testing.assert_allclose(d[row], _ccf_by_differences(s, alpha, i, j), rtol=0, atol=1e-6)


def test_ccf_of_a_single_shape_variable_is_empty() -> None:
    s = geoswim.System.from_toml_string(
        'version = 1\n[curvature]\ntype = "links"\nlengths = [1.0, 1.0]\n'
    )
    assert s.n_shapes == 1
    assert s.ccf([0.3]).shape == (0, 3)


# ----------------------------------------------------------------- symmetries


@given(shapes(-2.5, 2.5))
def test_purcell_mirror_symmetry(alpha: Tuple[float, float]) -> None:
    """Mirroring the body (alpha -> -alpha) flips y and theta: A_x is odd, A_y and A_theta even."""
    s = geoswim.System.preset("purcell")
    a = s.connection(alpha)
    b = s.connection([-alpha[0], -alpha[1]])
    np.testing.assert_allclose(a[0], -b[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(a[1:], b[1:], rtol=0, atol=1e-10)
    np.testing.assert_allclose(s.metric(alpha), s.metric([-alpha[0], -alpha[1]]), rtol=1e-10, atol=1e-14)


@given(st.sampled_from(geoswim.PRESETS), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_metric_is_symmetric_positive_definite(name: str, u: float, v: float) -> None:
    s = geoswim.System.preset(name)
    (lo1, hi1), (lo2, hi2) = s.default_range
    m = s.metric([lo1 + (hi1 - lo1) * u, lo2 + (hi2 - lo2) * v])
    assert m.shape == (2, 2) and m.dtype == np.float64
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0


# ------------------------------------------------------------------------ CCF


def _bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """se(2) bracket of twists (x, y, theta)."""
    return np.array([a[1] * b[2] - b[1] * a[2], b[0] * a[2] - a[0] * b[2], 0.0])


def _ccf_by_differences(s: geoswim.System, alpha: Any, i: int, j: int, h: float = 1e-4) -> np.ndarray:
    """DA_ij = -(dA_j/da_i - dA_i/da_j) + [A_i, A_j], by central differences from Python."""

    def column(k: int, shift_dim: int, step: float) -> np.ndarray:
        x = np.array(alpha, dtype=np.float64)
        x[shift_dim] += step
        return s.connection(x)[:, k]

    d_aj_di = (column(j, i, h) - column(j, i, -h)) / (2 * h)
    d_ai_dj = (column(i, j, h) - column(i, j, -h)) / (2 * h)
    a = s.connection(alpha)
    return -(d_aj_di - d_ai_dj) + _bracket(a[:, i], a[:, j])


@pytest.mark.parametrize(
    ("name", "alpha"), [("purcell", (0.5, -0.3)), ("piecewise", (1.0, 0.5)), ("serpenoid", (3.0, -2.0))]
)
def test_ccf_matches_independent_differences(name: str, alpha: Tuple[float, float]) -> None:
    s = geoswim.System.preset(name)
    d = s.ccf(alpha)
    assert d.shape == (3,) and d.dtype == np.float64
    np.testing.assert_allclose(d, _ccf_by_differences(s, alpha, 0, 1), rtol=0, atol=1e-6)


# ------------------------------------------------------------------ overrides


def test_total_length_and_elongation() -> None:
    assert geoswim.System.preset("piecewise").total_length([1.0, 0.5]) == pytest.approx(1.0, abs=1e-13)
    s = geoswim.System.preset("piecewise", elongation="quadratic:0.05")
    # lambda = 1 + 0.05 kappa^2 on two halves with kappa = 1 and 0.5
    assert s.total_length([1.0, 0.5]) == pytest.approx(1 + 0.05 * (0.5 * 1.0 + 0.5 * 0.25), abs=1e-12)
    absolute = geoswim.System.preset("piecewise", elongation="absolute:0.1")
    assert absolute.total_length([1.0, -0.5]) == pytest.approx(1 + 0.1 * 0.75, abs=1e-12)


def test_length_and_drag_coefficient_scale_as_expected() -> None:
    alpha = [0.7, -0.4]
    base = geoswim.System.preset("purcell")
    long = geoswim.System.preset("purcell", length=2.0)
    stiff = geoswim.System.preset("purcell", drag_coefficient=3.0)
    a, m = base.connection(alpha), base.metric(alpha)
    # A_x, A_y scale with L, A_theta is dimensionless; M ~ c L^3
    np.testing.assert_allclose(long.connection(alpha)[:2], 2.0 * a[:2], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(long.connection(alpha)[2], a[2], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(long.metric(alpha), 8.0 * m, rtol=1e-12)
    np.testing.assert_allclose(stiff.connection(alpha), a, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(stiff.metric(alpha), 3.0 * m, rtol=1e-12)


def test_drag_ratio_and_base_frame_overrides() -> None:
    alpha = [1.0, 0.5]
    s = geoswim.System.preset("piecewise")
    r = geoswim.System.preset("piecewise", drag_ratio=1.5)
    tail = geoswim.System.preset("piecewise", base_frame="tail")
    assert not np.allclose(s.connection(alpha), r.connection(alpha))
    assert not np.allclose(s.connection(alpha), tail.connection(alpha))
    # the dissipated power does not depend on the body frame
    np.testing.assert_allclose(tail.metric(alpha), s.metric(alpha), rtol=1e-10)
    assert 'base_frame = "tail"' in tail.to_toml() and "drag_ratio = 1.5" in r.to_toml()


def test_from_toml_with_overrides(tmp_path: Path) -> None:
    path = tmp_path / "snake.toml"
    path.write_text(LINKS4_TOML)
    s = geoswim.System.from_toml(path, drag_ratio=3.0, length=2.0)
    assert s == geoswim.System.from_toml(str(path), drag_ratio=3.0, length=2.0)
    assert s == geoswim.System.from_toml_string(LINKS4_TOML, drag_ratio=3.0, length=2.0)
    assert s != geoswim.System.from_toml(path)
    assert "length = 2.0" in s.to_toml()


# ---------------------------------------------------------- pickle and TOML


def _systems() -> List[geoswim.System]:
    return [
        geoswim.System.preset("purcell"),
        geoswim.System.preset("serpenoid", drag_ratio=1.8),
        geoswim.System.preset(
            "piecewise", elongation="quadratic:0.05", base_frame="tail", drag_coefficient=0.3, length=1.7
        ),
        geoswim.System.from_toml_string(LINKS4_TOML),
        geoswim.System.from_toml_string(
            'version = 1\nelongation = { type = "tabulated", curvature = [-6.0, 0.0, 6.0], '
            "stretch = [1.2, 1.0, 1.2] }\n[curvature]\ntype = \"piecewise\"\nsegments = 2\n"
            "[grid]\nrange = [-3.0, 3.0]\n"
        ),
    ]


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_pickle_round_trip(protocol: int) -> None:
    for s in _systems():
        t = pickle.loads(pickle.dumps(s, protocol=protocol))
        assert type(t) is geoswim.System and t == s and t is not s
        assert t.to_toml() == s.to_toml()
        alpha = [0.3 * (k + 1) for k in range(s.n_shapes)]
        assert np.array_equal(t.connection(alpha), s.connection(alpha))
        assert np.array_equal(t.metric(alpha), s.metric(alpha))


def test_native_object_pickles_too() -> None:
    inner = geoswim.System.preset("piecewise", elongation="absolute:0.1")._inner
    again = pickle.loads(pickle.dumps(inner))
    assert isinstance(again, _geoswim.System) and again == inner


def test_to_toml_round_trip(tmp_path: Path) -> None:
    for k, s in enumerate(_systems()):
        text = s.to_toml()
        assert text.startswith("version = 1")
        assert geoswim.System.from_toml_string(text) == s
        path = tmp_path / f"system{k}.toml"
        path.write_text(text)
        assert geoswim.System.from_toml(path) == s


def test_systems_are_immutable_and_not_constructible_directly() -> None:
    s = geoswim.System.preset("purcell")
    with pytest.raises(AttributeError):
        s.name = "other"  # type: ignore[misc]
    with pytest.raises(AttributeError):
        s._inner = None  # type: ignore[assignment]
    with pytest.raises(TypeError):
        geoswim.System()
    with pytest.raises(TypeError):
        hash(s)
    assert s != "purcell"


# ---------------------------------------------------------- stub vs runtime


def _stub_signatures() -> Dict[str, Tuple[List[str], List[str]]]:
    stub = Path(_geoswim.__file__).resolve().parent / "_geoswim.pyi"
    tree = ast.parse(stub.read_text())
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "System"]
    out: Dict[str, Tuple[List[str], List[str]]] = {}
    for fn in cls.body:
        if not isinstance(fn, ast.FunctionDef):
            continue
        if any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list):
            out[fn.name] = (["<property>"], [])
            continue
        args = [a.arg for a in fn.args.posonlyargs + fn.args.args if a.arg != "self"]
        out[fn.name] = (args, [a.arg for a in fn.args.kwonlyargs])
    return out


def test_stub_matches_the_native_module() -> None:
    stub = _stub_signatures()
    runtime = {
        name
        for name, value in vars(_geoswim.System).items()
        if not name.startswith("_") or name in ("__reduce__", "__eq__")
    }
    assert set(stub) == runtime, "stub and native class list different members"
    for name, (args, kwonly) in stub.items():
        member = inspect.getattr_static(_geoswim.System, name)
        if args == ["<property>"]:
            assert not callable(member), name
            continue
        if name in ("__reduce__", "__eq__"):
            continue
        params = list(inspect.signature(getattr(_geoswim.System, name)).parameters.values())
        params = [p for p in params if p.name != "self"]
        got_args = [p.name for p in params if p.kind is not inspect.Parameter.KEYWORD_ONLY]
        got_kwonly = [p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]
        assert (got_args, got_kwonly) == (args, kwonly), name
    for exc in ("GeoswimError", "ConfigError", "ShapeError", "SingularError", "StretchError"):
        assert getattr(geoswim, exc) is getattr(_geoswim, exc)


def test_public_constructors_pass_every_override_to_the_one_native_constructor() -> None:
    from geoswim._system import _OVERRIDES

    native = inspect.signature(_geoswim.System.build).parameters
    assert list(native) == ["source", "value", "overrides"]
    for name in ("preset", "from_toml", "from_toml_string"):
        public = inspect.signature(getattr(geoswim.System, name)).parameters.values()
        kwonly = [p.name for p in public if p.kind is inspect.Parameter.KEYWORD_ONLY]
        assert tuple(kwonly) == _OVERRIDES, name
    # each override reaches the system, and a bad one names its field
    base = geoswim.System.preset("piecewise")
    for key, value in [
        ("elongation", "quadratic:0.05"),
        ("drag_ratio", 3.0),
        ("drag_coefficient", 2.0),
        ("base_frame", "head"),
        ("length", 2.0),
        ("head_drag", 0.5),
    ]:
        changed = geoswim.System.preset("piecewise", **{key: value})
        assert changed != base, key
        assert geoswim.System.from_toml_string(base.to_toml(), **{key: value}) == changed, key
    with pytest.raises(geoswim.ConfigError, match="elongation"):
        geoswim.System.preset("piecewise", elongation="quadratik:0.1")
    with pytest.raises(ValueError, match="preset, file, text"):
        _geoswim.System.build("url", "x", {k: None for k in _OVERRIDES})
