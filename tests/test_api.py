"""The public API's style: explicit `__all__` lists whose names exist, type hints on every public
function, and options keyword-only after the obvious positional arguments."""

import importlib
import inspect

import pytest

MODULES = [
    "rotorjax",
    "rotorjax.analyses",
    "rotorjax.model",
    "rotorjax.identify",
    "rotorjax.cli",
    "rotorjax.plots",
    "rotorjax.examples",
]


def public_functions():
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in mod.__all__:
            obj = getattr(mod, attr)
            if inspect.isfunction(obj):
                yield f"{name}.{attr}", obj


@pytest.mark.parametrize("name", MODULES)
def test_all_lists_exist_and_resolve(name):
    mod = importlib.import_module(name)
    assert isinstance(mod.__all__, list) and len(set(mod.__all__)) == len(mod.__all__)
    missing = [a for a in mod.__all__ if not hasattr(mod, a)]
    assert not missing, missing


def test_every_public_function_is_annotated():
    bad = []
    for name, fn in public_functions():
        sig = inspect.signature(fn)
        args = [p for p, v in sig.parameters.items() if v.annotation is inspect.Parameter.empty]
        if args or sig.return_annotation is inspect.Signature.empty:
            bad.append((name, args, sig.return_annotation is inspect.Signature.empty))
    assert not bad, bad


# the positional (or positional-or-keyword) parameters each function may have; the rest keyword-only
POSITIONAL = {
    "modes": ["rotor", "rpm"],
    "campbell": ["rotor", "rpm"],
    "critical_speeds": ["rotor"],
    "unbalance_response": ["rotor", "unbalance", "rpm"],
    "sensitivity": ["rotor", "rpm"],
    "batch_modes": ["rotor", "samples", "rpm"],
    "batch_critical_speeds": ["rotor", "samples"],
    "batch_campbell": ["rotor", "samples", "rpm"],
    "batch_map": ["fn", "xs"],
    "find_peaks": ["rpm", "amplitude"],
    "replace_values": ["rotor", "values"],
    "gravity_load": ["rotor"],
    "static_deflection": ["rotor"],
}


@pytest.mark.parametrize("name", sorted(POSITIONAL))
def test_options_are_keyword_only(name):
    import rotorjax

    sig = inspect.signature(getattr(rotorjax, name))
    positional = [
        p for p, v in sig.parameters.items() if v.kind in (v.POSITIONAL_ONLY, v.POSITIONAL_OR_KEYWORD, v.VAR_POSITIONAL)
    ]
    assert positional == POSITIONAL[name]
    assert not any(v.kind is v.VAR_KEYWORD for v in sig.parameters.values()), "options spelled out, not **kw"


def test_identify_options_are_keyword_only():
    import rotorjax.identify as rid

    for fn, positional in [
        (rid.fit, ["residual_fn", "u0", "data", "n_data"]),
        (rid.identify, ["study"]),
        (rid.starting_points, ["parameterisation", "starts"]),
        (rid.natural_frequency, ["hz", "sigma_hz"]),
        (rid.critical_speed, ["hz", "sigma_hz"]),
        (rid.response_peak, ["hz", "sigma_hz"]),
    ]:
        sig = inspect.signature(fn)
        assert [p for p, v in sig.parameters.items() if v.kind is v.POSITIONAL_OR_KEYWORD] == positional, fn


def test_one_batch_map():
    import rotorjax
    import rotorjax.identify as rid

    assert not hasattr(rid, "batch_map")
    assert inspect.unwrap(rotorjax.batch_map) is rotorjax.analyses.batch_map  # under its float64 wrapper


def test_no_private_cross_package_imports():
    """A subpackage reaches another subpackage only through its public names: `from ..analyses
    import node_index`, never `from ..analyses._response import node_index` (the private modules
    are free to move). Checked on the import statements of every module under rotorjax/."""
    import ast
    import pathlib

    root = pathlib.Path(importlib.import_module("rotorjax").__file__).parent
    bad = []
    for path in root.rglob("*.py"):
        package = path.relative_to(root).parts[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom) or node.level == 0 or not node.module:
                continue
            # the package the import resolves into, relative to rotorjax/
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            target = (*base, *node.module.split("."))
            # a private name may be reached only inside the package that holds it (or below it)
            for i, part in enumerate(target):
                if part.startswith("_") and tuple(package[:i]) != target[:i]:
                    bad.append(f"{path.relative_to(root)}:{node.lineno}: from {'.' * node.level}{node.module}")
                    break
    assert not bad, bad
