"""Every public function names the argument, the value and what it expects when an argument has
the wrong type, before any run. PyO3's own conversions named neither ("'int' object is not an
instance of 'str'", "Can't extract `str` to `Vec`", "'int' object is not iterable")."""

import pytest

import rocs
from conftest import SPACE

ref = rocs.Case.reference


@pytest.mark.parametrize("call, message", [
    (lambda: rocs.simulate("ref", 120), "case = 'ref': expected a rocs.Case or None, got str"),
    (lambda: rocs.simulate(None, "120"), "speed_kmh: expected a number, got str"),
    (lambda: rocs.simulate(None, None), "speed_kmh: expected a number, got NoneType"),
    (lambda: rocs.check_discretisation(3, 120), "case = 3: expected a rocs.Case or None, got int"),
    (lambda: rocs.simulate_many(3, 120), "cases = 3: expected a list of rocs.Case"),
    (lambda: rocs.simulate_many([[1.0]], 120, paths="m1"), "paths = 'm1': expected a list of str, got str"),
    (lambda: rocs.simulate_many([[1.0]], 120, paths=[1]), "paths[0] = 1: expected a str, got int"),
    (lambda: rocs.simulate_many([[1.0]], 120, paths=["m1"], case="x"), "case = 'x': expected a rocs.Case"),
    (lambda: rocs.simulate_many([[1.0]], 120, paths=["m1"], threads=1.5), "threads = 1.5: expected an integer, got float"),
    (lambda: rocs.evaluate([1], [[1.0]]), "problem = [1]: expected a dict (a SALib problem), got list"),
    (lambda: rocs.evaluate({"names": ["m1"]}, [[10.0]], 150, 5), "output = 5: expected a statistic's name or a list of them"),
    (lambda: rocs.evaluate({"names": ["m1"]}, [[10.0]], 150, [5]), "output = 5: expected a str, got int"),
    (lambda: rocs.salib_problem("paper5", 3), "case = 3: expected a rocs.Case or None, got int"),
    (lambda: rocs.sweep(SPACE, steps=2.5), "steps = 2.5: expected an integer, got float"),
    (lambda: rocs.sweep(SPACE, steps=None), "steps: expected an integer, got None"),
    (lambda: rocs.sobol(SPACE, 4, [150], outputs="std"), "outputs = 'std': expected a list of str, got str"),
    (lambda: rocs.sobol(SPACE, 4, [150], outputs=[1]), "outputs[0] = 1: expected a str, got int"),
    (lambda: rocs.sobol(SPACE, 4, [150], second_order=1), "second_order = 1: expected a bool, got int"),
    (lambda: rocs.sobol(SPACE, 4, [150], conf_level=None), "conf_level: expected a number, got NoneType"),
    (lambda: rocs.optimise(SPACE, [150], method=None), "method = None: expected a str, got NoneType"),
    (lambda: rocs.optimise(SPACE, [150], objective=1), "objective = 1: expected a str, got int"),
    (lambda: rocs.optimise(SPACE, [150], joint=1), "joint = 1: expected a bool, got int"),
    (lambda: rocs.optimise(SPACE, [150], budget=None), "budget: expected an integer, got None"),
    (lambda: rocs.Case.from_toml(1), "text = 1: expected a str (TOML text), got int"),
    (lambda: rocs.Case.from_toml("", 1), "source_name = 1: expected a str, got int"),
    (lambda: rocs.Case.from_file(1), "path = 1: expected a str or os.PathLike, got int"),
    (lambda: ref().set(1, 2), "path = 1: expected a str (a dotted case path), got int"),
    (lambda: ref().update([1]), "values = [1]: expected a dict {path: value}, got list"),
    (lambda: ref().update({1: 2}), "values key = 1: expected a str (a dotted case path), got int"),
    (lambda: ref()[1], "path = 1: expected a str (a dotted case path), got int"),
    (lambda: 1 in ref(), "path = 1: expected a str (a dotted case path), got int"),
])
def test_a_wrong_type_names_the_argument_and_what_it_expects(call, message):
    with pytest.raises(TypeError) as err:
        call()
    assert str(err.value).startswith(message), str(err.value)
