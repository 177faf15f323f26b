"""rocs.Case: the reference case, paths, round trips, and errors identical to the CLI's."""

import copy
import pickle

import numpy as np
import pytest

import rocs
from conftest import cli_error


def test_reference_case_values():
    c = rocs.Case.reference()
    assert c.name == "chen2023"
    assert c["rail.bending_stiffness"] == 2.1e5
    assert c["pantograph.masses[0]"] == 10.31
    assert c["pantograph.masses"] == [10.31, 6.15, 15.3]
    assert c["line.n_spans"] == 30 and isinstance(c["line.n_spans"], int)
    assert c["rail.beam"] == "timoshenko"
    assert c.speeds_kmh == [90.0, 120.0, 150.0]
    assert c.evaluation_window_m == (80.0, 160.0)
    assert "rail.bending_stiffness" in c and "rail.EI" not in c
    with pytest.raises(KeyError, match="rail.EI"):
        c["rail.EI"]


def test_set_and_round_trip(tmp_path):
    c = rocs.Case.reference()
    c.set("rail.bending_stiffness", 1.89e5)
    c["pantograph.masses[0]"] = 9.5
    c.set("line.span_length", 7)  # an int for a real field, as --set line.span_length=7
    c.set("simulation.speeds_kmh", np.array([100.0, 130.0]))
    c.set("rail.mass_per_length", np.float32(8.5))
    assert c["line.span_length"] == 7.0 and isinstance(c["line.span_length"], float)
    assert c["pantograph.masses"] == [9.5, 6.15, 15.3]
    assert c.speeds_kmh == [100.0, 130.0]
    assert c["rail.mass_per_length"] == 8.5

    back = rocs.Case.from_toml(c.to_toml())
    assert back == c and back.to_toml() == c.to_toml()
    path = tmp_path / "my.toml"
    path.write_text(c.to_toml())
    # A case read from a file also remembers the file's directory (relative profile paths
    # resolve against it), so it equals the text's case in content, not as a tree.
    assert rocs.Case.from_file(path).to_toml() == c.to_toml()
    assert rocs.Case.from_file(str(path)) == rocs.Case.from_file(path)
    assert pickle.loads(pickle.dumps(c)) == c
    d = copy.deepcopy(c)
    d.set("rail.bending_stiffness", 2.0e5)
    assert c["rail.bending_stiffness"] == 1.89e5 and d != c
    assert c.to_dict()["rail"]["bending_stiffness"] == 1.89e5


def test_partial_toml_keeps_the_reference_values():
    c = rocs.Case.from_toml("[line]\nn_spans = 12\n[evaluation]\nfirst_span = 3\nlast_span = 9\n")
    assert c["line.n_spans"] == 12
    assert c["rail.bending_stiffness"] == 2.1e5
    assert c.evaluation_window_m == (16.0, 72.0)


def test_to_toml_is_the_cli_effective_case(cli):
    c = rocs.Case.reference()
    c.set("rail.bending_stiffness", 1.89e5)
    c.set("pantograph.masses[1]", 5.5)
    out = cli("case", "--set", "rail.bending_stiffness=1.89e5", "--set", "pantograph.masses[1]=5.5").stdout
    assert out.split("\n", 1)[1] == c.to_toml()


def test_update_is_all_or_nothing():
    c = rocs.Case.reference()
    with pytest.raises(rocs.CaseError, match="supports.stiffness"):
        c.set("supports.model", "explicit")  # needs stiffness and mass too
    c.update({"supports.model": "explicit", "supports.stiffness": 1e5, "supports.mass": 1.0})
    assert c["supports.stiffness"] == 1e5
    before = c.to_toml()
    with pytest.raises(rocs.CaseError):
        c.update({"rail.bending_stiffness": 1.0e5, "rail.mass_per_length": -1})
    assert c.to_toml() == before


def test_a_dict_value_merges_into_its_table():
    # It replaced the whole table, and the case then failed for the keys the dict left out.
    c = rocs.Case.reference()
    c.update({"rail": {"bending_stiffness": 3.0e5}, "pantograph.masses[0]": 9.0})
    assert c["rail.bending_stiffness"] == 3.0e5
    assert c["rail.beam"] == "timoshenko"
    assert c["pantograph.masses"] == [9.0, 6.15, 15.3]
    with pytest.raises(rocs.CaseError, match="rail.stiffnes"):
        c.set("rail", {"stiffnes": 1.0})


@pytest.mark.parametrize(
    "path, value, cli_value",
    [
        ("rail.mass_per_length", -1, "-1"),
        ("pantograph.masses[0]", 0.0, "0.0"),
        ("simulation.time_step", 0.01, "0.01"),
        ("evaluation.last_span", 31, "31"),
        ("line.span_length", float("nan"), "nan"),
        ("simulation.speeds_kmh", [90, -5], "[90, -5]"),
        ("rail.bending_stifness", 1.0, "1.0"),
        ("rail.bending_stiffness", "stiff", "stiff"),
        ("pantograph.masses[7]", 1.0, "1.0"),
    ],
)
def test_case_errors_have_the_cli_message(cli, path, value, cli_value):
    c = rocs.Case.reference()
    before = c.to_toml()
    with pytest.raises(rocs.CaseError) as err:
        c.set(path, value)
    assert c.to_toml() == before, "a failed set leaves the case unchanged"
    p = cli("case", "--set", f"{path}={cli_value}", expect=2)
    # An unknown key's source is the call, where the command line names its option.
    expected = cli_error(p.stderr).replace("--set:", f'Case.set("{path}", {value!r}):')
    assert str(err.value) == expected
    assert isinstance(err.value, ValueError)


def test_file_errors_have_the_cli_message(cli, tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("[rail\nbeam = 1")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[rail]\nEI = 3\n")
    for path in [broken, unknown, tmp_path / "missing.toml"]:
        with pytest.raises(rocs.CaseError) as err:
            rocs.Case.from_file(path)
        assert str(err.value) == cli_error(cli("case", "--case", path, expect=2).stderr)
    with pytest.raises(rocs.CaseError, match="malformed TOML"):
        rocs.Case.from_toml("[rail\nbeam = 1", "mine.toml")


def test_unsupported_values_are_type_errors():
    with pytest.raises(TypeError, match="object"):
        rocs.Case.reference().set("rail.bending_stiffness", object())


@pytest.mark.skipif(not __import__("os").path.exists("/dev/zero"), reason="needs /dev/zero")
def test_an_endless_case_file_is_a_case_error_not_a_full_memory():
    # It was read to its end: /dev/zero filled the memory.
    with pytest.raises(rocs.CaseError, match="MiB, the most rocs reads from such a file"):
        rocs.Case.from_file("/dev/zero")


def test_deep_or_self_referential_values_are_case_errors_not_a_crash():
    # Converting them recursed without limit: a segmentation fault (stack overflow) that took
    # the interpreter down. In a subprocess, so that a crash fails this test only.
    import subprocess
    import sys

    code = """
import rocs
loop = []
loop.append(loop)
deep = {}
cur = deep
for _ in range(100000):
    cur["a"] = {}
    cur = cur["a"]
for value, path in [(loop, "simulation.speeds_kmh"), (deep, "rail")]:
    try:
        rocs.Case.reference().set(path, value)
    except rocs.CaseError as e:
        print(e)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("`simulation.speeds_kmh[0][0][0]") and "nested more than 16" in lines[0]
    assert lines[1].startswith("`rail.a.a.a") and "nested more than 16" in lines[1]


def test_huge_ints_and_none_name_the_field():
    c = rocs.Case.reference()
    with pytest.raises(rocs.CaseError) as err:
        c.set("rail.bending_stiffness", 2**70)  # was OverflowError: Python int too large ...
    assert str(err.value).startswith("`rail.bending_stiffness` = 1180591620717411303424: ")
    assert "-2^63..=2^63-1" in str(err.value)
    with pytest.raises(rocs.CaseError, match=r"^`pantograph.masses\[1\]` = -1180591620717411303424"):
        c.update({"pantograph.masses": [1.0, -(2**70), 3.0]})
    with pytest.raises(TypeError, match=r"^`rail.bending_stiffness`: .*NoneType"):
        c.set("rail.bending_stiffness", None)
    assert c == rocs.Case.reference()


def test_numpy_complex_and_time_values_are_refused_not_converted():
    # The Python audit of session 14: a complex lost its imaginary part and a timedelta64 was
    # its count of units, in a case value and in a speed.
    case = rocs.Case.reference()
    for value in (np.complex128(2e5 + 1j), np.timedelta64(180000), np.datetime64("2026-01-01")):
        with pytest.raises(TypeError, match="rail.bending_stiffness.*kind"):
            case.set("rail.bending_stiffness", value)
        with pytest.raises(TypeError, match="speed_kmh.*kind"):
            rocs.simulate(None, value)
    assert case["rail.bending_stiffness"] == rocs.Case.reference()["rail.bending_stiffness"]
    with pytest.raises(ValueError, match=r"speed_kmh = 1000.*out of the range of a float"):
        rocs.simulate(None, 10**400)
    # NumPy integers and floats are numbers.
    case.set("rail.bending_stiffness", np.float32(2e5))
    case.set("line.n_spans", np.int64(30))


def test_the_docstring_example_and_repr():
    case = rocs.Case.reference()
    case.update({"line.n_spans": 12, "evaluation.first_span": 3, "evaluation.last_span": 9})
    assert case["line.n_spans"] == 12
    text = repr(case)
    assert "Δt = auto," in text and " s s" not in text, text
    case.set("simulation.time_step", 5e-4)
    assert "Δt = 0.0005 s," in repr(case), repr(case)


def test_set_errors_speak_of_the_python_call_not_the_cli_option():
    # They said "--set: unknown key ...", the command line's option.
    c = rocs.Case.reference()
    for call, expected in [
        (lambda: c.set("rail.bending_stifness", 1.0), 'Case.set("rail.bending_stifness", 1.0): unknown key `rail.bending_stifness`'),
        (lambda: c.__setitem__("rail.x", "a"), "Case.set(\"rail.x\", 'a'): unknown key `rail.x`"),
        (lambda: c.set("rail", {"stiffnes": 1.0}), "Case.set(\"rail\", {'stiffnes': 1.0}): unknown key `rail.stiffnes`"),
        (lambda: c.update({"line.n_span": 12}), 'Case.update({"line.n_span": 12}): unknown key `line.n_span`'),
    ]:
        with pytest.raises(rocs.CaseError) as err:
            call()
        assert str(err.value).startswith(expected + ";"), str(err.value)
        assert "--set" not in str(err.value)
