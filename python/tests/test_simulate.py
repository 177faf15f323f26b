"""rocs.simulate: the same numbers as `rocs simulate`, to the last digit."""

import json

import numpy as np
import pytest

import rocs
from conftest import cli_error


def test_simulate_equals_the_cli_summary_and_histories(cli, tmp_path):
    out = tmp_path / "sim"
    cli("simulate", "--speed", "120", "--set", "rail.bending_stiffness=1.89e5", "--no-plots", "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    case = rocs.Case.reference()
    case.set("rail.bending_stiffness", 1.89e5)
    run = rocs.simulate(case, 120)

    assert run.stats == summary["speeds"][0]  # every statistic, bit for bit
    assert summary["case"]["rail"] == case.to_dict()["rail"]

    csv = np.loadtxt(out / "contact_force_120.csv", delimiter=",", skiprows=1)
    header = (out / "contact_force_120.csv").read_text().split("\n", 1)[0].split(",")
    assert header == list(run.table)
    for j, name in enumerate(header):
        np.testing.assert_array_equal(run.table[name], csv[:, j], err_msg=name)


def test_run_arrays_are_consistent():
    run = rocs.simulate(None, 150)
    n = run.time_steps + 1
    for a in (run.time, run.position, run.contact_force, run.contact_force_filtered,
              run.rail_displacement, run.panhead_displacement):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,)
    # x = v t
    np.testing.assert_allclose(run.position, run.time * 150 / 3.6, rtol=1e-12, atol=1e-12)
    a, b = run.window
    lo, hi = run.window_m
    assert run.position[a] >= lo and run.position[a - 1] < lo
    assert run.position[b - 1] < hi and run.position[b] >= hi
    # The statistics, recomputed with NumPy on the window (σ is the population σ).
    f = run.contact_force_filtered[a:b]
    assert run.stats["samples"] == b - a
    assert run.stats["mean_N"] == pytest.approx(np.mean(f), rel=1e-12)
    assert run.stats["std_N"] == pytest.approx(np.std(f), rel=1e-10)
    assert run.stats["max_N"] == np.max(f) and run.stats["min_N"] == np.min(f)
    loss = 100.0 * np.count_nonzero(run.contact_force[a:b] <= 0) / (b - a)
    assert run.stats["contact_loss_pct"] == pytest.approx(loss, abs=1e-12)
    assert run.speed_kmh == 150.0
    # A Run is frozen: its arrays too (a write changed run.table, not run.stats).
    with pytest.raises(ValueError, match="read-only"):
        run.contact_force[:] = 0.0


def test_blow_up_is_a_simulation_error_with_the_cli_message(cli, tmp_path):
    case = rocs.Case.reference()
    case.set("simulation.newmark_beta", 0.05)
    with pytest.raises(rocs.SimulationError) as err:
        rocs.simulate(case, 120)
    assert "numerical blow-up" in str(err.value)
    p = cli("simulate", "--speed", "120", "--set", "simulation.newmark_beta=0.05", "--no-plots",
            "--out", tmp_path / "x", expect=1)
    assert str(err.value) == cli_error(p.stderr)
    assert isinstance(err.value, RuntimeError)


def test_unsuitable_speed_is_a_case_error_with_the_cli_message(cli, tmp_path):
    # A fixed step: "auto" (the default) shrinks the step with the speed, so no speed is too fast.
    fixed = rocs.Case.reference()
    fixed.set("simulation.time_step", 0.001)
    for speed in ("5000", "0.001"):
        with pytest.raises(rocs.CaseError) as err:
            rocs.simulate(fixed, float(speed))
        p = cli("simulate", "--speed", speed, "--set", "simulation.time_step=0.001", "--no-plots",
                "--out", tmp_path / "x", expect=2)
        assert str(err.value) == cli_error(p.stderr)


def test_check_discretisation_equals_the_cli_check_and_its_sentence(cli, tmp_path):
    # The paper's discretisation at 40 km/h: not converged, mostly from the mesh.
    sets = ["simulation.time_step=1e-3", "line.elements_per_span=8"]
    out = tmp_path / "check"
    args = [a for s in sets for a in ("--set", s)]
    printed = cli("simulate", "--speed", "40", *args, "--check", "--no-plots", "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    case = rocs.Case.reference()
    for s in sets:
        key, value = s.split("=")
        case.set(key, float(value) if "." in value or "e" in value else int(value))
    check = rocs.check_discretisation(case, 40)

    advice = check.pop("advice")
    assert check == summary["discretisation_check"][0]  # every number, bit for bit
    assert advice in printed.stdout
    assert advice.startswith("40 km/h: not converged") and "from the mesh" in advice


@pytest.mark.parametrize("speed", [True, np.True_])
def test_a_bool_speed_is_a_type_error(speed):
    # Python's True is an int: it ran at 1 km/h (1.7 million steps, 40 s) without a word.
    with pytest.raises(TypeError, match="speed_kmh = True: expected a number, not a bool"):
        rocs.simulate(None, speed)
    with pytest.raises(TypeError, match="speed_kmh"):
        rocs.check_discretisation(None, speed)


def test_check_discretisation_refuses_a_finer_case_past_a_limit_before_any_run():
    # The Python audit of session 14: the base run (10 s) ran first, then a SimulationError
    # about an input limit of the half-step case.
    import time

    case = rocs.Case.reference()
    case.update({"line.n_spans": 2, "evaluation.first_span": 1, "evaluation.last_span": 2,
                 "line.elements_per_span": 2, "simulation.time_step": 0.0005})
    start = time.perf_counter()
    with pytest.raises(rocs.CaseError, match=r"simulation.time_step.*too small"):
        rocs.check_discretisation(case, 0.00768)
    assert time.perf_counter() - start < 2.0
