"""rocs — pantograph and rigid overhead conductor rail interaction, from Python.

The simulator is the Rust library ``rocs`` (the same code as the ``rocs`` command line); this
package converts Python values to it and back. Start with::

    import rocs
    case = rocs.Case.reference()                 # the paper's case (Chen et al. 2023)
    case.set("rail.bending_stiffness", 1.89e5)   # any key of the case file, SI units
    run = rocs.simulate(case, 120)               # one run at 120 km/h
    run.stats["std_N"], run.contact_force_filtered

    Y = rocs.evaluate(problem, X, speed_kmh=120, output="std")   # a SALib model function
    pandas.DataFrame(rocs.sobol("paper13", samples=256).table)    # rocs's own Sobol study

Every value is in SI units (km/h for speeds); ``help(rocs.simulate)`` and the stubs list them.
"""

from ._rocs import (
    PAPER13,
    STATISTICS,
    Case,
    CaseError,
    Run,
    SimulationError,
    StudyError,
    StudyResult,
    __version__,
    check_discretisation,
    evaluate,
    optimise,
    salib_problem,
    simulate,
    simulate_many,
    sobol,
    sweep,
)

__all__ = [
    "PAPER13",
    "STATISTICS",
    "Case",
    "CaseError",
    "Run",
    "SimulationError",
    "StudyError",
    "StudyResult",
    "__version__",
    "check_discretisation",
    "evaluate",
    "optimise",
    "salib_problem",
    "simulate",
    "simulate_many",
    "sobol",
    "sweep",
]
