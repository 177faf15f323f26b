"""Type stubs of the compiled module ``rocs._rocs`` (re-exported by ``rocs``).

Units: SI throughout (N, m, kg, s), speeds in km/h. Every function runs the Rust library with
the GIL released.
"""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

STATISTICS: List[str]
"""Columns of ``simulate_many``'s result: ``std_N``, ``mean_N``, ``max_N``, ``min_N``,
``stat_max_N`` (Fm + 3σ), ``stat_min_N`` (Fm − 3σ) [N], ``contact_loss_pct`` [%]."""

CaseValue = Union[float, int, str, bool, Sequence[Any], Mapping[str, Any]]
Output = str
"""One of ``"std"``, ``"mean"``, ``"max"``, ``"min"``, ``"stat_max"``, ``"stat_min"``,
``"contact_loss"``."""

Progress = Callable[[int, int], Any]
"""``progress(done, total)``, called from the calling thread as runs finish; an exception it
raises stops the batch."""

class CaseError(ValueError):
    """Invalid case (malformed TOML, unknown key, wrong type, value out of range); the message
    is the one the CLI prints after ``error:``."""

class SimulationError(RuntimeError):
    """A simulation failed (numerical blow-up). From batch functions it carries
    ``failed_rows`` and ``errors``."""

    failed_rows: List[int]
    errors: List[str]

class StudyError(ValueError):
    """Invalid study input: problem dict, output name, study setting."""

class Case:
    """A simulation case: the embedded reference case with changes, addressed by the dotted
    paths of the case file (``"rail.bending_stiffness"`` [N m²], ``"pantograph.masses[0]"``
    [kg]); validated on every change."""

    @staticmethod
    def reference() -> "Case":
        """The reference case ``chen2023``."""
    @staticmethod
    def from_toml(text: str, source_name: str = "<string>") -> "Case":
        """A case from TOML text (full, or only the keys that differ from the reference)."""
    @staticmethod
    def from_file(path: Union[str, "os.PathLike[str]"]) -> "Case":
        """A case from a TOML file, like ``rocs simulate --case FILE``."""
    def set(self, path: str, value: CaseValue) -> None:
        """Set the value at ``path`` (SI units); raises CaseError and leaves the case unchanged
        when invalid."""
    def update(self, values: Mapping[str, CaseValue]) -> None:
        """Set several values at once; only the result is validated; all or nothing."""
    def copy(self) -> "Case": ...
    def to_toml(self) -> str:
        """The effective case as TOML (every key)."""
    def to_dict(self) -> Dict[str, Any]:
        """The effective case as nested dicts (as in ``summary.json``)."""
    @property
    def name(self) -> str: ...
    @property
    def speeds_kmh(self) -> List[float]:
        """``simulation.speeds_kmh`` [km/h]."""
    @property
    def evaluation_window_m(self) -> Tuple[float, float]:
        """Evaluation window ``(start, end)`` along the line [m]."""
    def __getitem__(self, path: str) -> Any: ...
    def __setitem__(self, path: str, value: CaseValue) -> None: ...
    def __contains__(self, path: str) -> bool: ...

class Run:
    """One run: statistics and time histories (one sample per time step, ``t = 0`` first)."""

    @property
    def stats(self) -> Dict[str, Any]:
        """``speed_kmh``, ``mean_N``, ``std_N``, ``max_N``, ``min_N``, ``stat_max_N``,
        ``stat_min_N``, ``contact_loss_pct``, ``samples``, ``max_support_uplift_m``,
        ``time_steps`` — the keys of the CLI's ``summary.json``."""
    @property
    def speed_kmh(self) -> float: ...
    @property
    def time_steps(self) -> int: ...
    @property
    def window(self) -> Tuple[int, int]:
        """Sample range ``(start, stop)`` of the evaluation window."""
    @property
    def window_m(self) -> Tuple[float, float]:
        """Evaluation window along the line [m]."""
    @property
    def time(self) -> npt.NDArray[np.float64]:
        """Time [s]."""
    @property
    def position(self) -> npt.NDArray[np.float64]:
        """Contact-point position ``x = v t`` [m]."""
    @property
    def contact_force(self) -> npt.NDArray[np.float64]:
        """Raw contact force [N]."""
    @property
    def contact_force_filtered(self) -> npt.NDArray[np.float64]:
        """Low-pass filtered contact force (zero phase, ``evaluation.filter_cutoff``) [N]."""
    @property
    def rail_displacement(self) -> npt.NDArray[np.float64]:
        """Rail displacement at the contact point, from the unloaded rail [m]."""
    @property
    def panhead_displacement(self) -> npt.NDArray[np.float64]:
        """Panhead displacement in the rail's frame [m]."""
    @property
    def table(self) -> Dict[str, npt.NDArray[np.float64]]:
        """Histories under the CSV column names, for ``pandas.DataFrame(run.table)``."""

def simulate(case: Optional[Case], speed_kmh: float) -> Run:
    """Simulate ``case`` (None: the reference case) at ``speed_kmh`` [km/h], as
    ``rocs simulate --speed``. Raises CaseError (speed unsuited to the time step) or
    SimulationError (blow-up); Ctrl-C stops the run within milliseconds."""

def check_discretisation(case: Optional[Case], speed_kmh: float) -> Dict[str, Any]:
    """How far ``case`` (None: the reference case) at ``speed_kmh`` [km/h] is from converged,
    as ``rocs simulate --check-discretisation``: the ``discretisation_check`` entry of
    ``summary.json`` (changes with Δt/2 and 2× elements, Richardson ``estimated_error`` [N] per
    statistic) plus ``advice``, the sentence the command line prints. About five runs; Ctrl-C
    stops it within milliseconds."""

def simulate_many(
    cases: Union[Sequence[Case], npt.ArrayLike],
    speed_kmh: float,
    *,
    paths: Optional[Sequence[str]] = None,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> npt.NDArray[np.float64]:
    """Statistics of many runs, shape ``(runs, 7)``, columns ``STATISTICS``. ``cases`` is a list
    of Case, or (with ``paths``: case paths or the paper's labels) a matrix of values applied to
    ``case``. Parallel on ``threads`` (default all cores); Ctrl-C stops it. Each run stops once
    its statistics are final, as a study's does: equal to ``simulate``'s to rounding."""

@overload
def evaluate(
    problem: Mapping[str, Any],
    X: npt.ArrayLike,
    speed_kmh: float = 120.0,
    output: Output = "std",
    *,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> npt.NDArray[np.float64]: ...
@overload
def evaluate(
    problem: Mapping[str, Any],
    X: npt.ArrayLike,
    speed_kmh: float,
    output: Sequence[Output],
    *,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> npt.NDArray[np.float64]: ...

PAPER13: List[Tuple[str, str]]
"""The paper's 13 variables as ``(label, case path)``: labels accepted as names by
``evaluate`` and ``simulate_many``."""

def salib_problem(space: Optional["Space"] = "paper13", case: Optional[Case] = None) -> Dict[str, Any]:
    """A rocs parameter space (``"paper13"``, ``"paper5"``, space-file TOML text or its path) as a SALib
    problem dict with ``num_vars``, ``names``, ``paths``, ``bounds`` [SI] (and ``dists`` for
    normal parameters)."""

Space = Union[str, "os.PathLike[str]", Mapping[str, Any]]
"""``"paper13"``, ``"paper5"``, the TOML text of a space file (``[[parameter]]`` tables with
``path``, ``name``, ``range_pct`` or ``lower``/``upper``, ``distribution``), the path of one, or
a SALib problem dict with uniform ``bounds``. A string is TOML text when it has a line break or
parses as TOML with a ``parameter`` key; any other string but the two names is a path."""

class StudyResult:
    """Results of a study: ``table`` (``{column: list}``, for ``pandas.DataFrame``) and
    ``data`` (the library's full results as dicts and lists)."""

    @property
    def table(self) -> Dict[str, List[Any]]: ...
    @property
    def data(self) -> Any: ...
    def __len__(self) -> int: ...

def sweep(
    space: Optional[Space] = None,
    speeds_kmh: Optional[Sequence[float]] = None,
    steps: int = 9,
    *,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> StudyResult:
    """One-at-a-time sweeps, as ``rocs sweep`` (default space ``paper13``; speeds [km/h]
    default the case's). Table: the columns of ``sweep.csv``."""

def sobol(
    space: Optional[Space] = None,
    samples: int = 1024,
    speeds_kmh: Optional[Sequence[float]] = None,
    outputs: Optional[Sequence[Output]] = None,
    *,
    second_order: bool = False,
    scramble: Optional[int] = None,
    resamples: int = 1000,
    conf_level: float = 0.95,
    seed: int = 0,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> StudyResult:
    """Sobol indices on a Saltelli design, as ``rocs sensitivity``. Table: ``speed_kmh``,
    ``output``, ``parameter``, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (``indices.csv``)."""

def optimise(
    space: Optional[Space] = None,
    speeds_kmh: Optional[Sequence[float]] = None,
    method: str = "all",
    objective: Output = "std",
    *,
    joint: bool = False,
    weights: Optional[Sequence[float]] = None,
    budget: int = 100,
    initial: Optional[int] = None,
    seed: int = 0,
    case: Optional[Case] = None,
    threads: Optional[int] = None,
) -> StudyResult:
    """Minimise a statistic over design variables, as ``rocs optimize`` (``method``:
    ``"nn-ga"``, ``"ego"``, ``"direct"`` (CMA-ES), ``"both"`` or ``"all"``; default initial
    design: the CLI's (5 D maximin-LHS points, at most half the budget, at least what the
    method needs: the NN-GA's committee when it runs, else D + 2); default space ``paper5``). Table: the rows
    of ``optimum.csv``; data: ``optimum.json``. Ctrl-C stops it within a simulation's first
    steps or an optimiser's iteration."""
