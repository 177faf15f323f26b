"""rocs.sweep and rocs.sobol: the library's study plans; results equal the CLI's files."""

import csv
import json

import pytest

import rocs
from conftest import SPACE


def read_csv(path):
    """CSV columns, numbers as floats, empty cells as None."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))

    def value(text):
        if text == "":
            return None
        try:
            return float(text)
        except ValueError:
            return text

    return {k: [value(r[k]) for r in rows] for k in rows[0]}


def as_floats(column):
    return [float(v) if isinstance(v, (int, float)) else v for v in column]


def test_sobol_equals_rocs_sensitivity(cli, tmp_path):
    (tmp_path / "space.toml").write_text(SPACE)
    out = tmp_path / "sens"
    cli("sensitivity", "--space", tmp_path / "space.toml", "-n", "4", "--speed", "150",
        "--resamples", "10", "--out", out)
    result = rocs.sobol(SPACE, samples=4, speeds_kmh=[150], resamples=10)
    expected = read_csv(out / "indices.csv")
    assert list(result.table) == list(expected)
    for k in expected:
        assert as_floats(result.table[k]) == expected[k], k
    assert result.data == json.loads((out / "indices.json").read_text())
    assert len(result) == 3

    pandas = pytest.importorskip("pandas")  # optional: the table converts as it is
    df = pandas.DataFrame(result.table)
    assert df.shape == (3, 7) and list(df["parameter"]) == ["EI", "m1", "k1"]


def test_sweep_equals_rocs_sweep(cli, tmp_path):
    space = '[[parameter]]\npath = "pantograph.masses[0]"\nname = "m1"\nrange_pct = 20\n'
    (tmp_path / "space.toml").write_text(space)
    out = tmp_path / "sweep"
    cli("sweep", "--space", tmp_path / "space.toml", "--steps", "3", "--speed", "150", "--out", out)
    result = rocs.sweep(space, speeds_kmh=[150], steps=3, threads=1)
    expected = read_csv(out / "sweep.csv")
    assert list(result.table) == list(expected)
    for k in expected:
        assert as_floats(result.table[k]) == expected[k], k
    assert result.table["error"] == [None, None, None]
    assert result.data == json.loads((out / "sweep.json").read_text())
    # The same space as a SALib problem dict.
    problem = {"names": ["m1"], "bounds": [[10.31 * (1 - 20 / 100), 10.31 * (1 + 20 / 100)]]}
    same = rocs.sweep(problem, speeds_kmh=[150], steps=3)
    assert same.table["std_N"] == result.table["std_N"]


def test_study_input_errors():
    with pytest.raises(rocs.StudyError, match="steps"):
        rocs.sweep("paper5", steps=1)
    with pytest.raises(rocs.StudyError, match="paper13"):
        rocs.sobol("paper14")
    with pytest.raises(rocs.StudyError):
        rocs.sobol(SPACE, samples=0)
    # The design is built whole before the first run: 2^24 base samples of paper13 would be
    # 26 GB, refused at once with the cap instead of failing an allocation minutes later.
    with pytest.raises(rocs.StudyError, match=r"1\.\.=1376592 .*2\^28 values"):
        rocs.sobol("paper13", samples=2**24)
    with pytest.raises(rocs.StudyError, match="sigma"):
        rocs.sobol(SPACE, samples=4, outputs=["sigma"])
    with pytest.raises(rocs.StudyError, match="method"):
        rocs.optimise("paper5", method="ga")
    with pytest.raises(rocs.StudyError, match="initial"):
        rocs.optimise("paper5", method="nn-ga", budget=10, initial=64)
    with pytest.raises(rocs.CaseError, match="speeds_kmh"):
        rocs.sweep("paper5", speeds_kmh=[-1.0])
    with pytest.raises(rocs.StudyError, match="unif"):
        rocs.sweep({"names": ["m1"], "bounds": [[8, 12]], "dists": ["norm"]})


def test_optimise_equals_rocs_optimize(cli, tmp_path):
    space = '[[parameter]]\npath = "pantograph.masses[0]"\nname = "m1"\nrange_pct = 20\n'
    (tmp_path / "space.toml").write_text(space)
    out = tmp_path / "opt"
    cli("optimize", "--space", tmp_path / "space.toml", "--speed", "150", "--method", "direct",
        "--budget", "12", "--seed", "3", "--out", out)
    result = rocs.optimise(space, speeds_kmh=[150], method="direct", budget=12, seed=3, threads=1)
    saved = json.loads((out / "optimum.json").read_text())
    assert result.data == saved
    expected = read_csv(out / "optimum.csv")
    assert list(result.table) == list(expected)
    for k in expected:
        assert as_floats(result.table[k]) == expected[k], k
    designs = result.table["design"]
    assert designs[0] == "nominal" and "rocs direct" in designs
    best = result.table["objective_std_N"][designs.index("rocs direct")]
    assert best <= result.table["objective_std_N"][0]  # verified, and no worse than nominal


@pytest.mark.parametrize("call, name", [
    (lambda v: rocs.sweep("paper5", steps=v), "steps"),
    (lambda v: rocs.sobol(SPACE, samples=v), "samples"),
    (lambda v: rocs.sobol(SPACE, samples=4, resamples=v), "resamples"),
    (lambda v: rocs.sobol(SPACE, samples=4, seed=v), "seed"),
    (lambda v: rocs.sobol(SPACE, samples=4, scramble=v), "scramble"),
    (lambda v: rocs.optimise("paper5", budget=v), "budget"),
    (lambda v: rocs.optimise("paper5", initial=v), "initial"),
    (lambda v: rocs.optimise("paper5", seed=v), "seed"),
])
def test_study_counts_name_the_argument_value_and_range(call, name):
    # Negative and huge ints were an OverflowError ("can't convert negative int to unsigned",
    # "int too big to convert") naming neither; True was taken as 1 (samples=True: a study of
    # one base sample).
    for v in [-1, 2**70]:
        with pytest.raises(ValueError, match=rf"^{name} = {v}: must be an integer in 0\.\.=2\^64-1"):
            call(v)
    with pytest.raises(TypeError, match=rf"^{name} = True: expected an integer"):
        call(True)


def test_study_speeds_refuse_bools():
    # [True] ran the sweep at 1 km/h (35 s).
    with pytest.raises(TypeError, match=r"speeds_kmh\[1\] = True: expected a number"):
        rocs.sweep("paper5", speeds_kmh=[150, True])
    with pytest.raises(TypeError, match="speeds_kmh: expected a list of numbers, got a string"):
        rocs.sobol(SPACE, samples=4, speeds_kmh="150")


def test_float_arguments_refuse_bools():
    # PyO3's own float took True as 1.0: a 100 % confidence level, a weight of 1.
    with pytest.raises(TypeError, match=r"^conf_level = True: expected a number, not a bool"):
        rocs.sobol(SPACE, samples=4, conf_level=True)
    with pytest.raises(TypeError, match=r"^weights\[1\] = True: expected a number, not a bool"):
        rocs.optimise("paper5", [90, 120], joint=True, weights=[1.0, True])


M1 = '[[parameter]]\npath = "pantograph.masses[0]"\nname = "m1"\nrange_pct = 20\n'


def test_the_default_initial_design_is_the_methods():
    # DIRECT needs D + 2 = 3 initial points on one variable; the NN-GA's 7 were asked of every
    # method, so a budget of 6 was refused ("initial design = 7: ... below the budget (6)").
    # The default is the library's (campaign::default_initial), shared with `rocs optimize`.
    r = rocs.optimise(M1, speeds_kmh=[150], method="direct", budget=6, threads=1)
    assert r.table["evaluations"][r.table["design"].index("rocs direct")] <= 6
    # A budget too small for the method names the budget and the smallest that works.
    with pytest.raises(rocs.StudyError, match=r'^`budget` = 3: must be at least 4: the method needs an initial design of 3 points for D = 1'):
        rocs.optimise(M1, speeds_kmh=[150], method="direct", budget=3)
    with pytest.raises(rocs.StudyError, match=r'^`budget` = 7: must be at least 8: the method needs an initial design of 7 points'):
        rocs.optimise(M1, speeds_kmh=[150], method="nn-ga", budget=7)


def test_space_text_and_paths_are_told_apart_by_the_rule(tmp_path):
    expected = rocs.salib_problem(M1)
    spaced = M1.replace("[[parameter]]", "[[ parameter ]]")
    inline = 'parameter = [{path = "pantograph.masses[0]", name = "m1", range_pct = 20}]'
    folder = tmp_path / "[[parameter]]"  # a path that contains the old marker
    folder.mkdir()
    (folder / "space.toml").write_text(M1)
    for space in [spaced, inline, str(folder / "space.toml"), folder / "space.toml"]:
        assert rocs.salib_problem(space) == expected, space
    assert rocs.sweep(inline, speeds_kmh=[150], steps=2, threads=1).table["parameter"] == ["m1"] * 2
    # Neither a name, TOML nor a readable file: the message says what a space string can be.
    with pytest.raises(rocs.StudyError, match=r'^space = "paper14": not "paper13", "paper5" or space-file TOML text'):
        rocs.salib_problem("paper14")
