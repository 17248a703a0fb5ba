"""The exception hierarchy and the mapping of every core error."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import geoswim
from geoswim import _geoswim
from conftest import unavailable


def test_hierarchy() -> None:
    assert issubclass(geoswim.GeoswimError, Exception)
    for cls in (geoswim.ConfigError, geoswim.ShapeError, geoswim.SingularError, geoswim.StretchError):
        assert issubclass(cls, geoswim.GeoswimError)
        assert cls.__module__ == "geoswim" and cls.__doc__
        err = pickle.loads(pickle.dumps(cls("message")))
        assert type(err) is cls and str(err) == "message"


@pytest.mark.parametrize(
    ("kind", "cls"),
    [
        ("unknown_preset", geoswim.ConfigError),
        ("invalid_parameter", geoswim.ConfigError),
        ("system_file", geoswim.ConfigError),
        ("shape_dimension", geoswim.ShapeError),
        ("non_finite_shape", geoswim.ShapeError),
        ("singular_pfaffian", geoswim.SingularError),
        ("non_positive_stretch", geoswim.StretchError),
        ("elongation_out_of_range", geoswim.StretchError),
        ("along_gait", geoswim.SingularError),
        ("io_not_found", FileNotFoundError),
        ("io_not_found_no_errno", FileNotFoundError),
        ("io_permission_denied", PermissionError),
        ("io_permission_denied_no_errno", PermissionError),
        ("io_is_a_directory", IsADirectoryError),
        ("io_other_no_errno", OSError),
        ("cancelled", KeyboardInterrupt),
    ],
)
def test_every_core_error_maps_to_its_class(kind: str, cls: type) -> None:
    """The one mapping (src/errors.rs core_err), variant by variant."""
    err = _geoswim._sample_error(kind)
    assert type(err) is cls, (kind, type(err))
    assert str(err)
    if isinstance(err, OSError) and err.errno is not None:
        assert err.filename == "/nowhere/system.toml"
        assert err.strerror == "cannot read system file"


def test_wrapped_errors_keep_the_outer_message() -> None:
    err = _geoswim._sample_error("along_gait")
    assert str(err).startswith("along the gait at t = 0.250000: along the gait at t = 0.500000: the drag block")


def test_sample_error_names_are_checked() -> None:
    with pytest.raises(ValueError, match="no sample error"):
        _geoswim._sample_error("nonsense")


# ------------------------------------------------------------------ ConfigError


def test_unknown_preset() -> None:
    with pytest.raises(geoswim.ConfigError, match=r"unknown system preset 'snail'.*purcell, serpenoid, piecewise"):
        geoswim.System.preset("snail")


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"elongation": "cubic:1"}, "elongation"),
        ({"elongation": "quadratic:nan"}, "elongation"),
        ({"base_frame": "middle"}, "base_frame"),
        ({"length": -1.0}, "length"),
        ({"length": 0.0}, "length"),
        ({"drag_coefficient": 0.0}, "drag_coefficient"),
        ({"drag_ratio": float("nan")}, "drag_ratio"),
        ({"drag_ratio": -2.0}, "drag_ratio"),
    ],
)
def test_invalid_parameter(overrides: Any, field: str) -> None:
    with pytest.raises(geoswim.ConfigError, match=field):
        geoswim.System.preset("piecewise", **overrides)


def test_links_cannot_stretch() -> None:
    with pytest.raises(geoswim.ConfigError, match="elongation"):
        geoswim.System.preset("purcell", elongation="quadratic:0.1")


def test_unknown_toml_key(tmp_path: Path) -> None:
    path = tmp_path / "bad_key.toml"
    path.write_text('version = 1\ndrag_ration = 2.0\n[curvature]\ntype = "piecewise"\n')
    with pytest.raises(geoswim.ConfigError, match="drag_ration") as info:
        geoswim.System.from_toml(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "text",
    [
        'version = 2\n[curvature]\ntype = "piecewise"\n',  # unsupported version
        'version = 1\n[curvature]\ntype = "spiral"\n',  # unknown curvature type
        "version = 1\n",  # no curvature
        "this is not toml",
        'version = 1\nlength = "long"\n[curvature]\ntype = "purcell"\n',  # wrong type
    ],
)
def test_bad_system_text(text: str) -> None:
    with pytest.raises(geoswim.ConfigError, match="<string>"):
        geoswim.System.from_toml_string(text)


def test_invalid_value_in_a_file(tmp_path: Path) -> None:
    path = tmp_path / "negative.toml"
    path.write_text('version = 1\nlength = -1.0\n[curvature]\ntype = "piecewise"\n')
    with pytest.raises(geoswim.ConfigError, match="length"):
        geoswim.System.from_toml(path)


# -------------------------------------------------------------------- OSError


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "does_not_exist.toml"
    with pytest.raises(FileNotFoundError) as info:
        geoswim.System.from_toml(path)
    assert info.value.filename == str(path)
    assert info.value.errno == 2
    assert not isinstance(info.value, geoswim.GeoswimError)


def test_directory_instead_of_a_file(tmp_path: Path) -> None:
    with pytest.raises(IsADirectoryError):
        geoswim.System.from_toml(tmp_path)


_UNREADABLE_CHILD = """
import sys
import geoswim
for path in sys.argv[1:]:
    try:
        geoswim.System.from_toml(path)
        print("loaded", path)
    except OSError as e:
        print(type(e).__name__, e.errno, e.filename)
"""


@pytest.mark.skipif(not hasattr(os, "geteuid"), reason="POSIX file permissions only")
def test_unreadable_file(tmp_path: Path) -> None:
    text = 'version = 1\n[curvature]\ntype = "purcell"\n'
    secret, public = tmp_path / "secret.toml", tmp_path / "public.toml"
    for p, mode in [(secret, 0), (public, 0o644)]:
        p.write_text(text)
        p.chmod(mode)
    if os.geteuid() != 0:
        with pytest.raises(PermissionError):
            geoswim.System.from_toml(secret)
        assert geoswim.System.from_toml(public).name == "purcell"
        return
    # Root reads any file (CAP_DAC_OVERRIDE): check in a child process run by setpriv
    # (util-linux) without the two capabilities that bypass file modes, with the readable
    # twin as the control (the child imports geoswim and reads files; only the mode differs).
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        unavailable("running as root and setpriv (util-linux) is missing: cannot drop CAP_DAC_OVERRIDE")
    assert setpriv is not None
    caps = "-dac_override,-dac_read_search"
    done = subprocess.run(
        [setpriv, f"--inh-caps={caps}", f"--bounding-set={caps}", sys.executable, "-c", _UNREADABLE_CHILD,
         str(secret), str(public)],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [f"PermissionError 13 {secret}", f"loaded {public}"], (
        done.stdout + done.stderr
    )


# ----------------------------------------------------------------- ShapeError


@pytest.mark.parametrize("alpha", [[], [1.0], [1.0, 2.0, 3.0]])
@pytest.mark.parametrize("method", ["connection", "metric", "ccf", "total_length"])
def test_wrong_length(method: str, alpha: Any) -> None:
    s = geoswim.System.preset("purcell")
    with pytest.raises(geoswim.ShapeError, match=f"has {len(alpha)} coordinates but the system has 2"):
        getattr(s, method)(alpha)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("method", ["connection", "metric", "ccf", "total_length"])
def test_non_finite(method: str, bad: float) -> None:
    s = geoswim.System.preset("piecewise")
    with pytest.raises(geoswim.ShapeError, match="not finite"):
        getattr(s, method)([0.5, bad])


@pytest.mark.parametrize("alpha", [1.0, [[1.0, 2.0]], np.zeros((2, 2)), ["a", "b"], [1.0, None], [[1.0], [2.0, 3.0]]])
def test_not_a_vector(alpha: Any) -> None:
    with pytest.raises(geoswim.ShapeError):
        geoswim.System.preset("purcell").connection(alpha)


# ---------------------------------------------------- SingularError, StretchError


def test_singular_pfaffian() -> None:
    # without lateral drag a straight body cannot resist sliding sideways
    s = geoswim.System.preset("piecewise", drag_ratio=0.0)
    with pytest.raises(geoswim.SingularError, match="singular"):
        s.connection([0.0, 0.0])
    with pytest.raises(geoswim.SingularError):
        s.connection_grid(3, range=(-1.0, 1.0))


def test_non_positive_stretch() -> None:
    s = geoswim.System.preset("piecewise", elongation="quadratic:-0.1")
    assert np.all(np.isfinite(s.connection([1.0, 1.0])))
    with pytest.raises(geoswim.StretchError, match="stretch"):
        s.connection([5.0, 5.0])


def test_outside_a_tabulated_curve() -> None:
    s = geoswim.System.from_toml_string(
        'version = 1\nelongation = { type = "tabulated", curvature = [-2.0, 0.0, 2.0], '
        'stretch = [1.1, 1.0, 1.1] }\n[curvature]\ntype = "piecewise"\n'
    )
    assert s.total_length([1.0, -1.0]) > 1.0
    with pytest.raises(geoswim.StretchError, match="outside the tabulated"):
        s.metric([3.0, 0.0])


# ------------------------------------------------------------------ ValueError


def test_grid_arguments() -> None:
    s = geoswim.System.preset("purcell")
    for n in (1, 0, -3):  # a ConfigError, not the OverflowError of a negative usize
        with pytest.raises(geoswim.ConfigError, match="n >= 2"):
            s.connection_grid(n)
    with pytest.raises(ValueError, match="lo < hi"):
        s.connection_grid(3, range=(1.0, -1.0))
    with pytest.raises(ValueError, match="lo < hi"):
        s.connection_grid(3, range=(0.0, float("nan")))
    with pytest.raises(ValueError, match="range"):
        s.connection_grid(3, range=[(0.0, 1.0), (0.0, 1.0), (0.0, 1.0)])
    with pytest.raises(ValueError, match="range"):
        s.connection_grid(3, range=(0.0, 1.0, 2.0))  # type: ignore[arg-type]
