"""The package explains itself: every public callable has a docstring that names its
parameters, ``help(gf.drop)`` is something to work from, and the type stubs shipped with the
package match what it accepts at run time."""

import ast
import inspect
import os
import pydoc

import grainfall as gf
from grainfall import _native

PKG = os.path.dirname(gf.__file__)

# The contact keywords that Simulation, impact and drop take (Material: rolling_friction).
CONTACT = [
    "tangential",
    "tangential_damping",
    "x_gammat",
    "tangential_beta",
    "tangential_restitution",
    "rolling",
    "k_roll",
    "gamma_roll",
]


def _stub(name):
    """The parsed stub file of the installed package."""
    path = os.path.join(PKG, name)
    assert os.path.exists(path), f"{name} is not shipped in {PKG}"
    with open(path, encoding="utf-8") as f:
        return ast.parse(f.read())


def _stub_defs(tree):
    """{name: FunctionDef} of the module's functions and {class: {name: FunctionDef}}."""
    funcs, classes = {}, {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            funcs[node.name] = node
        elif isinstance(node, ast.ClassDef):
            members = {}
            for m in node.body:
                if isinstance(m, ast.FunctionDef):
                    members.setdefault(m.name, m)
            classes[node.name] = members
    return funcs, classes


def _stub_params(fn):
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    return [n for n in names if n not in ("self", "cls")]


def _runtime_params(obj):
    """The named parameters of a callable (no self, no *args/**kwargs), or None."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    return [
        p.name
        for p in sig.parameters.values()
        if p.name not in ("self", "cls")
        and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]


def _public_members(cls):
    return [n for n in vars(cls) if not n.startswith("_")]


def _callables():
    """(qualified name, object, parameter names to find in its docstring)."""
    init_funcs, init_classes = _stub_defs(_stub("__init__.pyi"))
    nat_funcs, nat_classes = _stub_defs(_stub("_native.pyi"))
    out = []
    for name in ["impact", "restitution", "prepare", "drop", "drop_with_state"]:
        obj = getattr(gf, name)
        # the stub spells out what **options / **contact take
        out.append((name, obj, _stub_params(init_funcs[name])))
    for name in ["prepare", "drop_json", "impact_json"]:
        obj = getattr(_native, name)
        out.append((f"_native.{name}", obj, _runtime_params(obj)))
    for cls in [gf.Material, gf.Simulation, gf.Sample, gf.Result]:
        out.append((cls.__name__, cls, _runtime_params(cls) or []))
        for m in _public_members(cls):
            obj = getattr(cls, m)
            params = _runtime_params(obj) if callable(obj) else []
            out.append((f"{cls.__name__}.{m}", obj, params or []))
    return out


def test_every_public_callable_has_a_docstring_naming_its_parameters():
    missing = []
    for name, obj, params in _callables():
        doc = inspect.getdoc(obj) or ""
        if len(doc.strip()) < 10:
            missing.append(f"{name}: no docstring")
            continue
        for p in params:
            if p not in doc:
                missing.append(f"{name}: the docstring does not name {p!r}")
    assert not missing, "\n".join(missing)


def test_the_contact_keywords_are_documented_where_they_are_taken():
    for obj in [gf.Simulation, gf.impact, gf.drop, _native.drop_json, _native.impact_json]:
        doc = inspect.getdoc(obj)
        for k in CONTACT:
            assert k in doc, f"{obj.__name__}: {k}"
    assert "rolling_friction" in inspect.getdoc(gf.Material)
    for k in CONTACT:
        assert k in _runtime_params(gf.Simulation)
        assert k in _runtime_params(_native.drop_json)
        assert k in _runtime_params(_native.impact_json)


def test_help_of_drop_is_something_to_work_from():
    text = pydoc.render_doc(gf.drop, renderer=pydoc.plaintext)
    for word in ["h0_mm", "beta", "mm", "Returns", "Raises", "h_f_mm", "ValueError"]:
        assert word in text, f"help(gf.drop) lacks {word!r}:\n{text}"
    for obj in [gf.Simulation, gf.Material, gf.Sample, gf.impact, gf.prepare]:
        text = pydoc.render_doc(obj, renderer=pydoc.plaintext)
        assert "Parameters" in text or "Returns" in text, obj


def test_the_stubs_are_shipped_and_match_the_runtime():
    assert os.path.exists(os.path.join(PKG, "py.typed"))
    init_funcs, init_classes = _stub_defs(_stub("__init__.pyi"))
    nat_funcs, nat_classes = _stub_defs(_stub("_native.pyi"))
    problems = []
    # the package's functions: every runtime parameter is in the stub, in order
    for name, fn in init_funcs.items():
        rt = _runtime_params(getattr(gf, name))
        stub = _stub_params(fn)
        if stub[: len(rt)] != rt:
            problems.append(f"{name}: stub {stub} vs runtime {rt}")
    for name in gf.__all__:
        if name not in init_funcs and name not in init_classes and name != "__version__":
            if name not in nat_classes:
                problems.append(f"{name}: not in the stubs")
    # the native functions: the same parameters
    for name, fn in nat_funcs.items():
        rt = _runtime_params(getattr(_native, name))
        if rt != _stub_params(fn):
            problems.append(f"_native.{name}: stub {_stub_params(fn)} vs runtime {rt}")
    for name in ["prepare", "drop_json", "impact_json"]:
        if name not in nat_funcs:
            problems.append(f"_native.{name}: not in _native.pyi")
    # the classes: the same public members, the same parameters
    for cls in [gf.Material, gf.Simulation, gf.Sample]:
        stub = nat_classes.get(cls.__name__)
        if stub is None:
            problems.append(f"{cls.__name__}: not in _native.pyi")
            continue
        for m in _public_members(cls):
            if m not in stub:
                problems.append(f"{cls.__name__}.{m}: not in the stub")
        for m in stub:
            if not m.startswith("_") and not hasattr(cls, m):
                problems.append(f"{cls.__name__}.{m}: in the stub, not at run time")
        # pyo3 classes are made by __new__ (their stubs say so, as stubtest wants)
        init = _runtime_params(cls)
        if init and "__new__" not in stub:
            problems.append(f"{cls.__name__}(): no __new__ in the stub")
        if init is not None and "__new__" in stub and init != _stub_params(stub["__new__"]):
            problems.append(f"{cls.__name__}(): stub {_stub_params(stub['__new__'])} vs {init}")
        for m, fn in stub.items():
            obj = getattr(cls, m, None)
            if m.startswith("_") or obj is None or not callable(obj):
                continue
            rt = _runtime_params(obj)
            if rt is not None and rt != _stub_params(fn):
                problems.append(f"{cls.__name__}.{m}: stub {_stub_params(fn)} vs runtime {rt}")
    stub = init_classes["Result"]
    for m in _public_members(gf.Result):
        if m not in stub:
            problems.append(f"Result.{m}: not in the stub")
    assert not problems, "\n".join(problems)


def test_the_stubs_pass_mypy_stubtest(tmp_path):
    """mypy's stubtest compares the stubs with the imported package (skipped without mypy)."""
    import importlib.util
    import subprocess
    import sys

    import pytest

    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed (pip install mypy)")
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "grainfall"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stdout + r.stderr
