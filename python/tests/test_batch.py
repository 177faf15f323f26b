"""simulate_many and evaluate: the runs of `rocs sensitivity`, in parallel, whatever the threads."""

import re
import warnings

import numpy as np
import pytest

import rocs
from conftest import SPACE


def test_simulate_many_equals_simulate_and_does_not_depend_on_threads():
    a = rocs.Case.reference()
    b = rocs.Case.reference()
    b.set("rail.bending_stiffness", 1.89e5)
    stats = rocs.simulate_many([a, b], 150, threads=1)
    assert stats.shape == (2, len(rocs.STATISTICS))
    assert rocs.STATISTICS == ["std_N", "mean_N", "max_N", "min_N", "stat_max_N", "stat_min_N",
                               "contact_loss_pct"]
    for i, case in enumerate([a, b]):
        # A batch's run stops once its statistics are final (a study's run, its rail solved
        # sequentially in a lane); rocs.simulate runs to the end of the line with its rail's
        # solve spread over the lanes (another order of elimination): the same statistics to
        # rounding, measured within 2.1e-11 relative on the reference case (README, session 20).
        s = rocs.simulate(case, 150).stats
        np.testing.assert_allclose(stats[i], [s[k] for k in rocs.STATISTICS], rtol=1e-10, atol=0)
    np.testing.assert_array_equal(rocs.simulate_many([a, b], 150, threads=2), stats)
    # The matrix form: rows of values at paths (or the paper's labels) on a base case.
    x = np.array([[2.1e5], [1.89e5]])
    np.testing.assert_array_equal(rocs.simulate_many(x, 150, paths=["EI"]), stats)
    np.testing.assert_array_equal(
        rocs.simulate_many(x.tolist(), 150, paths=["rail.bending_stiffness"], case=a), stats)
    assert rocs.simulate_many([], 150).shape == (0, 7)


def test_evaluate_on_a_salib_sample_equals_rocs_sensitivity_outputs(cli, tmp_path):
    from SALib.sample import sobol as sobol_sample

    (tmp_path / "space.toml").write_text(SPACE)
    out = tmp_path / "sens"
    cli("sensitivity", "--space", tmp_path / "space.toml", "-n", "4", "--speed", "150",
        "--resamples", "10", "--out", out)
    nominal = [2.1e5, 10.31, 53415.0]
    problem = {
        "num_vars": 3,
        "names": ["EI", "m1", "k1"],
        "paths": ["rail.bending_stiffness", "pantograph.masses[0]", "pantograph.stiffnesses[0]"],
        "bounds": [[v * (1 - 20 / 100), v * (1 + 20 / 100)] for v in nominal],
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib warns about small, non-power-of-two N
        X = sobol_sample.sample(problem, 4, calc_second_order=False, scramble=False)
    rocs_x = np.loadtxt(out / "sample.csv", delimiter=",", skiprows=1)[:, 3:]
    np.testing.assert_array_equal(X, rocs_x)  # the same design …
    Y = rocs.evaluate(problem, X, speed_kmh=150, output="std")
    expected = np.loadtxt(out / "outputs_150.csv", skiprows=1)
    np.testing.assert_array_equal(Y, expected)  # … and the same outputs, bit for bit
    # Names that are paths need no `paths`; several outputs give one column each.
    by_path = dict(problem, names=problem["paths"])
    del by_path["paths"]
    Y2 = rocs.evaluate(by_path, X, 150, ["std", "max"], threads=1)
    assert Y2.shape == (len(X), 2)
    np.testing.assert_array_equal(Y2[:, 0], expected)


def test_batch_input_errors_come_before_any_run():
    ref = rocs.Case.reference()
    with pytest.raises(rocs.CaseError, match=r"row 1: `pantograph.masses\[0\]` = -1: must be > 0"):
        rocs.simulate_many([[10.0], [-1.0]], 120, paths=["m1"])
    with pytest.raises(rocs.CaseError, match="rail.EI"):
        rocs.simulate_many([[1.0]], 120, paths=["rail.EI"])
    with pytest.raises(rocs.CaseError, match="rail.beam"):
        rocs.simulate_many([[1.0]], 120, paths=["rail.beam"])
    fixed = rocs.Case.reference()
    fixed.set("simulation.time_step", 0.001)  # "auto" would shrink the step with the speed
    fixed.set("evaluation.last_span", 11)  # a one-span window: 72 samples at 400 km/h
    with pytest.raises(rocs.CaseError, match="too fast"):
        rocs.simulate_many([fixed], 400)
    with pytest.raises(rocs.CaseError, match="at most 500 km/h"):
        rocs.simulate_many([ref], 5000)
    with pytest.raises(rocs.CaseError, match="speed_kmh"):
        rocs.simulate_many([ref], -1)
    with pytest.raises(ValueError, match="shape"):
        rocs.simulate_many([1.0, 2.0], 120, paths=["m1"])
    with pytest.raises(TypeError, match="rocs.Case"):
        rocs.simulate_many([1.0], 120)
    with pytest.raises(ValueError, match="threads"):
        rocs.simulate_many([ref], 120, threads=0)
    problem = {"num_vars": 2, "names": ["EI"], "bounds": [[1, 2]]}
    with pytest.raises(rocs.StudyError, match=r"`num_vars` = 2, but there are 1 names"):
        rocs.evaluate(problem, [[2.0e5]])
    # Entries of the wrong type name the entry (pyo3's message named neither key nor value).
    for key, value, expected in [
        ("num_vars", "one", "an integer"),
        ("names", "EI", "a list of parameter names"),
        ("paths", [1], "a list of case paths"),
    ]:
        problem = {"names": ["EI"], "bounds": [[1, 2]], key: value}
        with pytest.raises(rocs.StudyError, match=f"problem: `{key}` = .*: must be {expected}"):
            rocs.evaluate(problem, [[2.0e5]])
    with pytest.raises(rocs.StudyError, match=r"`bounds` = \[\['a', 'b'\]\]: must be a list of"):
        rocs.sweep({"names": ["EI"], "bounds": [["a", "b"]]})
    with pytest.raises(rocs.StudyError, match="output"):
        rocs.evaluate({"names": ["EI"]}, [[2.0e5]], output="sigma")
    with pytest.raises(rocs.StudyError, match="names"):
        rocs.evaluate({"bounds": [[1, 2]]}, [[2.0e5]])


def test_failed_runs_are_reported_by_row():
    with pytest.raises(rocs.SimulationError, match=r"1 of 2 simulations failed \(first: row 1:") as err:
        rocs.simulate_many([[0.25], [0.05]], 150, paths=["simulation.newmark_beta"])
    assert err.value.failed_rows == [1]
    assert "numerical blow-up" in err.value.errors[0]


def test_salib_problem_is_the_rocs_space():
    p = rocs.salib_problem("paper13")
    assert p["num_vars"] == 13 and p["names"] == [label for label, _ in rocs.PAPER13]
    assert p["paths"] == [path for _, path in rocs.PAPER13]
    assert p["bounds"][0] == [8.0 * (1 - 20 / 100), 8.0 * (1 + 20 / 100)]
    assert "dists" not in p
    q = rocs.salib_problem(
        '[[parameter]]\npath = "rail.bending_stiffness"\nlower = 1.8e5\nupper = 2.2e5\n'
        'distribution = "normal"\n')
    assert q["dists"] == ["truncnorm"] and q["bounds"] == [[1.8e5, 2.2e5, 2.0e5, 1.0e4]]
    with pytest.raises(rocs.StudyError, match="log-uniform"):
        rocs.salib_problem('[[parameter]]\npath = "rail.bending_stiffness"\nrange_pct = 10\n'
                           'distribution = "log-uniform"\n')
    with pytest.raises(rocs.StudyError, match="paper13"):
        rocs.salib_problem("paper14")


def test_progress_is_reported_and_can_stop_the_batch():
    seen = []
    rocs.simulate_many([rocs.Case.reference()] * 3, 150, threads=1,
                       progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (3, 3) and all(t == 3 for _, t in seen)
    assert [d for d, _ in seen] == sorted(set(d for d, _ in seen))

    class Stop(Exception):
        pass

    def stop(done, total):
        if done >= 1:
            raise Stop

    with pytest.raises(Stop):
        rocs.simulate_many([rocs.Case.reference()] * 50, 150, threads=1, progress=stop)


def test_threads_are_checked_with_their_range():
    ref = rocs.Case.reference()
    # 5000 and more started threads until the system refused (half a minute), and -1 or 2**70
    # were an OverflowError without the argument; True was one thread.
    for threads in [1025, 10**6, -1, 2**70]:
        with pytest.raises(ValueError, match=rf"^threads = {threads}: must be .*1\.\.=1024"):
            rocs.simulate_many([ref], 150, threads=threads)
    with pytest.raises(TypeError, match="threads = True: expected an integer"):
        rocs.evaluate({"names": ["EI"]}, [[2.0e5]], 150, threads=True)
    with pytest.raises(ValueError, match="threads = 0"):
        rocs.sweep("paper5", threads=0)


def test_matrix_columns_that_would_be_ignored_are_refused():
    # Two columns setting one path: the first was silently overwritten.
    with pytest.raises(rocs.CaseError, match="columns 0 and 1 both set it"):
        rocs.evaluate({"names": ["EI", "rail.bending_stiffness"]}, [[1.0e5, 2.1e5]], 150)
    with pytest.raises(rocs.CaseError, match="columns 0 and 1"):
        rocs.simulate_many([[1.0e5, 2.0e5]], 150, paths=["EI", "EI"])
    # A speed column: every run is at speed_kmh, so the column was silently ignored.
    with pytest.raises(rocs.CaseError, match=r"simulation.speeds_kmh\[0\]`: not a column"):
        rocs.evaluate({"names": ["simulation.speeds_kmh[0]"]}, [[100.0], [200.0]], 150)
    # A non-numeric key: the message showed the checker's probe value 0, not the key's value.
    with pytest.raises(rocs.CaseError) as err:
        rocs.simulate_many([[1.0]], 120, paths=["rail.beam"])
    assert str(err.value) == ('`rail.beam`: is "timoshenko" in the case, not a number: a column '
                              "must be a numeric key, e.g. rail.bending_stiffness")


@pytest.mark.parametrize("X", [
    np.array([[2.0e5 + 1j]]),                       # the imaginary part was dropped
    np.array([[True]]),                             # True became 1.0 (then a "blow-up")
    np.array([["2e5"]]),                            # strings were parsed
    np.array([[None]], dtype=object),               # None became NaN
    np.array([["2020-01-01"]], dtype="datetime64[D]"),  # a date became its day number
])
def test_sample_matrices_of_other_dtypes_are_refused_not_cast(X):
    with pytest.raises(TypeError, match=re.escape(f"dtype {X.dtype}: expected a float or integer array")):
        rocs.evaluate({"names": ["EI"]}, X, 150)


def test_masked_and_empty_outputs_are_refused():
    masked = np.ma.masked_array([[2.0e5]], mask=[[True]])  # the mask was ignored
    with pytest.raises(ValueError, match="masked"):
        rocs.evaluate({"names": ["EI"]}, masked, 150)
    # output=[] returned an array of shape (rows, 0) after running every row.
    with pytest.raises(rocs.StudyError, match=r"output = \[\]"):
        rocs.evaluate({"names": ["EI"]}, [[2.0e5]], 150, output=[])
    # Plain ints and float32 are fine.
    assert rocs.evaluate({"names": ["m1"]}, np.empty((0, 1), dtype=np.int64), 150).shape == (0,)


def test_a_bool_speed_is_a_type_error_in_batches():
    with pytest.raises(TypeError, match="speed_kmh = True"):
        rocs.simulate_many([rocs.Case.reference()], True)
    with pytest.raises(TypeError, match="speed_kmh = True"):
        rocs.evaluate({"names": ["EI"]}, [[2.0e5]], True)


def test_a_progress_that_is_not_callable_is_refused_before_any_run():
    for call in (
        lambda p: rocs.simulate_many([rocs.Case.reference()], 150, progress=p),
        lambda p: rocs.sweep(SPACE, [150], 3, progress=p),
        lambda p: rocs.sobol(SPACE, 4, [150], progress=p),
    ):
        for bad in (5, "x"):
            with pytest.raises(TypeError, match="progress = .*expected a callable"):
                call(bad)


def test_a_bool_among_the_numbers_of_a_list_is_refused_with_its_position():
    # NumPy makes [[1.89e5, True]] a float array: the run was at m1 = 1.0.
    two = {"names": ["EI", "m1"]}
    for X, where in [
        ([[1.89e5, True]], "X[0][1] = True"),
        ([[1.89e5, 10.0], (2.0e5, np.True_)], "X[1][1] = True"),
    ]:
        with pytest.raises(TypeError, match=rf"^{re.escape(where)}: expected a number, not a bool"):
            rocs.evaluate(two, X, 150)
    with pytest.raises(TypeError, match=r"^cases\[0\]\[0\] = False: expected a number"):
        rocs.simulate_many([[False, 1.89e5]], 150, paths=["m1", "EI"])
    # An object array with a bool is refused by its dtype, as before.
    with pytest.raises(TypeError, match="^X: the sample matrix has dtype object"):
        rocs.evaluate(two, np.array([[1.89e5, True]], dtype=object), 150)
