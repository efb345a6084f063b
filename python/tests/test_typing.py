"""The package's typing files: python/deepbin/py.typed marks the package as typed, and
python/deepbin/_core.pyi describes the compiled module as it is: the same public functions,
constants, exceptions and Simulator members as deepbin._core, the same parameter names, and
the base classes the exceptions really have. pyproject.toml declares ranges, not pins."""

from __future__ import annotations

import ast
import inspect
import re
import tomllib

from conftest import SOURCE_DIR
from deepbin import _core

PACKAGE_DIR = SOURCE_DIR / "python" / "deepbin"


def stub() -> ast.Module:
    return ast.parse((PACKAGE_DIR / "_core.pyi").read_text())


def public(names) -> set[str]:
    return {n for n in names if not n.startswith("_")}


def stub_names(body) -> dict[str, ast.AST]:
    out = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


def bound_parameters(function) -> list[str]:
    """Parameter names from pybind11's signature line, e.g. 'reset(self: ..., seed: int, ...)'."""
    first_line = function.__doc__.splitlines()[0]
    inside = first_line[first_line.index("(") + 1 : first_line.rindex(")")]
    names = []
    depth = 0
    token = ""
    for ch in inside + ",":
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        if ch == "," and depth == 0:
            names.append(token.split(":")[0].strip())
            token = ""
        else:
            token += ch
    return [n for n in names if n]


def test_py_typed_ships_beside_the_stub():
    assert (PACKAGE_DIR / "py.typed").is_file()
    assert (PACKAGE_DIR / "_core.pyi").is_file()


def test_stub_has_exactly_the_modules_public_names():
    names = stub_names(stub().body)
    module_names = public(dir(_core))
    assert public(names) == module_names


def test_stub_exceptions_have_the_bound_bases():
    names = stub_names(stub().body)
    for name in ("ConfigError", "CatalogError", "InvalidAction", "RenderError"):
        node = names[name]
        assert isinstance(node, ast.ClassDef)
        bases = [b.id for b in node.bases if isinstance(b, ast.Name)]
        assert bases == [getattr(_core, name).__mro__[1].__name__], name


def test_stub_functions_take_the_bound_parameters():
    names = stub_names(stub().body)
    for name in ("set_log_level", "graspdb_cache_file_name", "project_to_pixel", "lit_color"):
        node = names[name]
        assert isinstance(node, ast.FunctionDef), name
        assert [a.arg for a in node.args.args] == bound_parameters(getattr(_core, name)), name


def test_stub_simulator_has_the_bound_methods_and_properties():
    node = stub_names(stub().body)["Simulator"]
    members = stub_names(node.body)
    bound = public(vars(_core.Simulator))
    assert public(members) == bound
    for name, member in members.items():
        attribute = inspect.getattr_static(_core.Simulator, name)
        if isinstance(attribute, property):
            decorators = [d.id for d in member.decorator_list if isinstance(d, ast.Name)]
            assert decorators == ["property"], name
        elif name == "__init__":
            assert [a.arg for a in member.args.args] == bound_parameters(_core.Simulator.__init__), name
        else:
            assert [a.arg for a in member.args.args] == bound_parameters(getattr(_core.Simulator, name)), name


def test_pyproject_declares_ranges_and_requirements_pin():
    pyproject = tomllib.loads((SOURCE_DIR / "python" / "pyproject.toml").read_text())
    requirements = [*pyproject["build-system"]["requires"], *pyproject["project"]["dependencies"],
                    *pyproject["project"]["optional-dependencies"]["test"]]
    for requirement in requirements:
        assert "==" not in requirement, requirement
        assert re.search(r">=[^,]+,<", requirement), f"{requirement}: a lower and an upper bound"
    pins = (SOURCE_DIR / "python" / "requirements.txt").read_text().split("\n")
    pinned = {line.split("==")[0].lower() for line in pins if "==" in line and not line.startswith("#")}
    for requirement in pyproject["project"]["dependencies"]:
        assert re.split(r"[<>=]", requirement)[0].lower() in pinned, requirement
