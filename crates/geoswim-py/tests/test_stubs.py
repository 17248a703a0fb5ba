"""_geoswim.pyi lists every native class member and function with the runtime's parameter names."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Dict, List, Tuple

import pytest

from geoswim import _geoswim

Signature = Tuple[List[str], List[str]]


def _args(fn: ast.FunctionDef) -> Signature:
    args = [a.arg for a in fn.args.posonlyargs + fn.args.args if a.arg != "self"]
    return args, [a.arg for a in fn.args.kwonlyargs]


def _stub() -> ast.Module:
    return ast.parse((Path(_geoswim.__file__).resolve().parent / "_geoswim.pyi").read_text())


def _runtime(obj: object) -> Signature:
    params = [p for p in inspect.signature(obj).parameters.values() if p.name != "self"]  # type: ignore[arg-type]
    return (
        [p.name for p in params if p.kind is not inspect.Parameter.KEYWORD_ONLY],
        [p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY],
    )


@pytest.mark.parametrize("cls_name", ["Gait", "OptimalCoordinates", "EmpiricalConnection", "EmpiricalField"])
def test_class_stub_matches_runtime(cls_name: str) -> None:
    (cls,) = [n for n in _stub().body if isinstance(n, ast.ClassDef) and n.name == cls_name]
    stub: Dict[str, ast.FunctionDef] = {f.name: f for f in cls.body if isinstance(f, ast.FunctionDef)}
    native = getattr(_geoswim, cls_name)
    runtime = {n for n in vars(native) if not n.startswith("_") or n in ("__reduce__", "__eq__", "__new__")}
    expected = set(stub) | ({"__new__"} if "__init__" in stub else set())
    assert expected - {"__init__"} == runtime - ({"__new__"} - expected), cls_name
    for name, fn in stub.items():
        if name in ("__reduce__", "__eq__"):
            continue
        if any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list):
            assert not callable(inspect.getattr_static(native, name)), name
            continue
        target = native if name == "__init__" else getattr(native, name)
        assert _runtime(target) == _args(fn), f"{cls_name}.{name}"


def test_function_stubs_match_runtime() -> None:
    stub = {f.name: f for f in _stub().body if isinstance(f, ast.FunctionDef) and not f.name.startswith("_")}
    runtime = {n for n, v in vars(_geoswim).items() if callable(v) and not isinstance(v, type) and not n.startswith("_")}
    assert set(stub) == runtime
    for name, fn in stub.items():
        assert _runtime(getattr(_geoswim, name)) == _args(fn), name
