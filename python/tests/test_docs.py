"""help() and IDEs: every public name has a docstring and a signature, and the stubs cover it."""

import ast
import inspect
import pathlib

import rocs

STUB = pathlib.Path(__file__).resolve().parents[1] / "rocs" / "_rocs.pyi"


def test_every_public_name_is_documented_and_in_the_stubs():
    tree = ast.parse(STUB.read_text())
    stubbed = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            stubbed.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            stubbed.add(node.target.id)
    missing = set(rocs.__all__) - stubbed
    assert not missing, f"not in {STUB.name}: {sorted(missing)}"
    for name in rocs.__all__:
        obj = getattr(rocs, name)
        if callable(obj):
            assert obj.__doc__ and len(obj.__doc__) > 40, name
    for fn in (rocs.simulate, rocs.simulate_many, rocs.evaluate, rocs.sweep, rocs.sobol,
               rocs.salib_problem, rocs.check_discretisation):
        params = inspect.signature(fn).parameters
        for p in params:
            assert p in fn.__doc__, (fn.__name__, p)
    assert "km/h" in rocs.simulate.__doc__ and "[N]" in rocs.simulate_many.__doc__
    for method in ("set", "update", "to_toml", "from_toml", "from_file", "reference"):
        assert getattr(rocs.Case, method).__doc__, method
