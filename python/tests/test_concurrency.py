"""The GIL is released while rocs computes, and Ctrl-C stops a long batch."""

import signal
import subprocess
import sys
import threading
import time

import pytest

import rocs


@pytest.mark.parametrize("call", [
    lambda: rocs.simulate(None, 120),
    lambda: rocs.simulate_many([rocs.Case.reference()] * 2, 120, threads=1),
], ids=["simulate", "simulate_many"])
def test_rocs_releases_the_gil(call):
    # While rocs runs in another thread, this thread keeps executing Python: the longest pause
    # between its ticks is a small part of the call. Holding the GIL would stop it throughout.
    span = {}

    def work():
        span["start"] = time.perf_counter()
        call()
        span["end"] = time.perf_counter()

    ticks = []
    worker = threading.Thread(target=work)
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    inside = [t for t in ticks if span["start"] <= t <= span["end"]]
    duration = span["end"] - span["start"]
    assert len(inside) > 1000, (len(inside), duration)
    gaps = [b - a for a, b in zip([span["start"]] + inside, inside + [span["end"]])]
    assert max(gaps) < 0.5 * duration, (max(gaps), duration)


def test_two_python_threads_simulate_concurrently():
    # Two Python threads, each running three simulations on one Rust thread, against the same
    # six runs one after the other in one thread. Three runs each at 40 km/h (3.75 times the
    # steps of a run at 150 km/h, which took only 0.03 s by session 10, so that the fixed costs
    # of each call and scheduling noise weighed too much) keep the timings well above
    # scheduling noise; three runs are below the 4 from which simulate_many runs a group in
    # lock-step, so each call runs them one by one. Released GIL: the two Python threads take
    # about half the sequential time; held GIL: all of it. The assertion sits half-way.
    # Whether a second core is free is measured apart, with a call that Rust itself spreads
    # over two threads (two lock-step groups of 8 runs): a six-run call would be one group on
    # one thread, and faster than the one-by-one runs for another reason (lock-step).
    case = rocs.Case.reference()
    speed_kmh = 40

    def one():
        rocs.simulate_many([case] * 3, speed_kmh, threads=1)

    def sequential():
        one()
        one()

    def python_threads():
        threads = [threading.Thread(target=one) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    def rust_one_thread():
        rocs.simulate_many([case] * 16, speed_kmh, threads=1)

    def rust_two_threads():
        rocs.simulate_many([case] * 16, speed_kmh, threads=2)

    def timed(fn):
        t = time.perf_counter()
        fn()
        return time.perf_counter() - t

    # Interleaved, best of three: other processes on the machine disturb single measurements.
    fns = (sequential, python_threads, rust_one_thread, rust_two_threads)
    times = {f: [] for f in fns}
    for _ in range(3):
        for f in times:
            times[f].append(timed(f))
    seq, py, rust1, rust2 = (min(times[f]) for f in fns)
    print(f"6 runs: one thread {seq:.2f} s, two Python threads {py:.2f} s; 16 runs in Rust: "
          f"one thread {rust1:.2f} s, two {rust2:.2f} s")
    if rust2 > 0.85 * rust1:
        pytest.skip(f"no second core free on this machine (16 runs on two Rust threads "
                    f"{rust2:.2f} s, on one {rust1:.2f} s): concurrency cannot be measured")
    assert py < 0.75 * seq, (seq, py)


INTERRUPTIBLE = """
import signal, sys, time
import rocs
# A process started in the background by a non-interactive shell (`cmd &`, as CI may be run)
# inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler: the Ctrl-C
# this test sends was dropped and the batch finished (CI of 4de445d). Ctrl-C at a terminal
# always has the handler; install it so the test measures rocs, not how it was started.
signal.signal(signal.SIGINT, signal.default_int_handler)
CALL
print("started", flush=True)
t = time.perf_counter()
try:
    call()
except KeyboardInterrupt:
    print(f"interrupted {time.perf_counter() - t:.2f}", flush=True)
    sys.exit(42)
print(f"finished {time.perf_counter() - t:.2f}", flush=True)
"""

# Each call takes far longer than the time the test waits before its Ctrl-C (2 s unless WAIT
# says otherwise) plus the bound on how soon it must stop.
LONG_CALLS = {
    # 6000 runs take about 25 s on 2 cores (2000 took 8.5 s once session 19 made lock-step
    # runs 1.5 × faster: too close to the wait plus twice the bound).
    "simulate_many": """
cases = [rocs.Case.reference()] * 6000
call = lambda: rocs.simulate_many(cases, 120, threads=2)
""",
    # One run on a long line with a small step: about 11–20 s (5.8 million steps) in the
    # solver's time loop, which answered Ctrl-C only when the run ended. (At Δt = 1e-5 the
    # run took 6 s in session 19's fast minutes, at 5e-6 5.4 s in session 24's: too close to
    # the wait plus twice the bound, 6 s.)
    "simulate": """
case = rocs.Case.reference()
case.update({"line.n_spans": 60, "evaluation.last_span": 50, "simulation.time_step": 2.5e-6})
call = lambda: rocs.simulate(case, 120)
""",
    # The same run, then with twice its steps (Δt/2) and with twice its elements: about 60 s
    # (70 s for `rocs simulate --check-discretisation` on it, its own run included), which
    # answered Ctrl-C only when the whole check ended.
    "check_discretisation": """
case = rocs.Case.reference()
case.update({"line.n_spans": 60, "evaluation.last_span": 50, "simulation.time_step": 1e-5})
call = lambda: rocs.check_discretisation(case, 120)
""",
    # Three optimisers with the default budget of 100 evaluations at 40 km/h (slow runs): 30 s
    # on 2 cores (`rocs optimize --speed 40`), which answered Ctrl-C only when it ended. The
    # Ctrl-C comes in the optimisers' comparison (WAIT), past the box corners and the initial
    # design (about 5 s), so that the optimisers must stop, not only the campaign's stages.
    "optimise": """
call = lambda: rocs.optimise("paper5", [40], method="all", threads=2)
""",
}


WAIT = {"optimise": 8.0}

# The same calls with a tenth of the work (a tenth of the runs, or ten times the step), timed
# to completion: times ten, each must outlast the wait plus twice its bound. Otherwise a call
# that ignored Ctrl-C could end by itself within the bound and pass. (The optimisers' work does
# not scale so simply; their wait of 8 s is a quarter of the 30 s they take.)
TENTH_CALLS = {
    "simulate_many": LONG_CALLS["simulate_many"].replace("* 6000", "* 600"),
    "simulate": LONG_CALLS["simulate"].replace("2.5e-6", "2.5e-5"),
    "check_discretisation": LONG_CALLS["check_discretisation"].replace("1e-5", "1e-4"),
}
BOUND = {"simulate_many": 5.0, "simulate": 2.0, "check_discretisation": 2.0, "optimise": 2.0}


@pytest.mark.parametrize("name", TENTH_CALLS)
def test_the_long_calls_outlast_the_wait_before_ctrl_c(name):
    assert TENTH_CALLS[name] != LONG_CALLS[name]
    program = INTERRUPTIBLE.replace("CALL", TENTH_CALLS[name])
    out = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    finished = [line for line in out.splitlines() if line.startswith("finished")]
    assert finished, out
    whole = 10.0 * float(finished[0].split()[1])
    print(f"{name}: about {whole:.1f} s uninterrupted")
    assert whole > WAIT.get(name, 2.0) + 2.0 * BOUND[name], whole


@pytest.mark.parametrize("name", LONG_CALLS)
def test_ctrl_c_stops_a_long_call(name):
    program = INTERRUPTIBLE.replace("CALL", LONG_CALLS[name])
    p = subprocess.Popen([sys.executable, "-c", program], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(WAIT.get(name, 2.0))
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate(timeout=120)
        stopped = time.perf_counter() - sent
    finally:
        p.kill()
    assert p.returncode == 42, out
    assert out.startswith("interrupted"), out
    # simulate_many: the runs in flight finish (a run takes well under a second), none start.
    # simulate, check_discretisation: the solver stops within a few hundred steps, milliseconds.
    # optimise: the runs in flight stop so, the optimisers after their batch in progress (a
    # surrogate iteration, tens of milliseconds).
    print(f"{name}: stopped {stopped:.3f} s after SIGINT")
    assert stopped < BOUND[name], stopped
