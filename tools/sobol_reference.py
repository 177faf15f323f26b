#!/usr/bin/env python3
"""Generate golden reference files for rocs' Sobol sensitivity-analysis core.

Writes (relative to the repository root):

* ``tests/reference/sobol_sequence.json`` -- the first 1024 points of the
  unscrambled Sobol' sequence (Joe & Kuo 2008 direction numbers) from
  ``scipy.stats.qmc.Sobol(d=26, scramble=False)``; 26 = 2 x 13 parameters.
* ``tests/reference/salib_sobol.json`` -- SALib's Saltelli/Sobol' sample
  (unit-cube bounds, ``scramble=False``, ``skip_values=0``) and SALib's
  ``sobol.analyze`` point estimates for the Ishigami function (N = 256,
  second order on and off) and for the Sobol' G-function (D = 5, N = 64,
  second order), together with the model outputs ``Y`` the estimates were
  computed from, so the Rust analysis can be compared on identical outputs.

Floats are written with ``repr`` (shortest round-trip), i.e. losslessly.

Usage (from the repository root):

    pip install SALib scipy numpy
    python3 tools/sobol_reference.py
"""

import importlib.metadata as md
import json
import os
import sys

import numpy as np
from scipy.stats import qmc
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample
from SALib.test_functions import Ishigami

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "tests", "reference")
GENERATED_BY = "python3 tools/sobol_reference.py — do not edit by hand"


def versions():
    return {p: md.version(p) for p in ("SALib", "scipy", "numpy")} | {
        "python": sys.version.split()[0]
    }


def floats(a):
    """Nested lists of Python floats (json writes them with repr)."""
    return np.asarray(a, dtype=float).tolist()


def upper_triangle(m):
    """SALib's S2 (D x D, NaN off the strict upper triangle) as ragged rows:
    row j holds S2[j, j+1 .. D-1]."""
    d = m.shape[0]
    return [[float(m[j, k]) for k in range(j + 1, d)] for j in range(d)]


def g_function(x, a):
    return np.prod((np.abs(4.0 * x - 2.0) + a) / (1.0 + a), axis=1)


def salib_case(name, d, n, second_order, model, **model_meta):
    unit = {"num_vars": d, "names": [f"x{i + 1}" for i in range(d)],
            "bounds": [[0.0, 1.0]] * d}
    x = sobol_sample.sample(unit, n, calc_second_order=second_order,
                            scramble=False, skip_values=0)
    y = model(x)
    si = sobol_analyze.analyze(unit, y, calc_second_order=second_order,
                               num_resamples=1000, conf_level=0.95, seed=1)
    case = {
        "name": name,
        "dimension": d,
        "base_samples": n,
        "second_order": second_order,
        **model_meta,
        "sample": floats(x),
        "outputs": floats(y),
        "S1": floats(si["S1"]),
        "ST": floats(si["ST"]),
        "S1_conf": floats(si["S1_conf"]),
        "ST_conf": floats(si["ST_conf"]),
    }
    if second_order:
        case["S2"] = upper_triangle(si["S2"])
        case["S2_conf"] = upper_triangle(si["S2_conf"])
    return case


def main():
    os.makedirs(OUT, exist_ok=True)
    ver = versions()

    d, n = 26, 1024
    pts = qmc.Sobol(d=d, scramble=False).random(n)
    seq = {
        "generated_by": GENERATED_BY,
        "versions": ver,
        "call": f"scipy.stats.qmc.Sobol(d={d}, scramble=False).random({n})",
        "dimension": d,
        "points": floats(pts),
    }
    with open(os.path.join(OUT, "sobol_sequence.json"), "w") as f:
        json.dump(seq, f, separators=(",", ":"))
        f.write("\n")

    a, b = 7.0, 0.1

    def ishigami(x_unit):
        # Same scaling as SALib.util.scale_samples: u * (ub - lb) + lb.
        lb, ub = -np.pi, np.pi
        x = x_unit * (ub - lb) + lb
        return Ishigami.evaluate(x, A=a, B=b)

    g_a = np.array([0.0, 1.0, 4.5, 9.0, 99.0])
    cases = [
        salib_case("ishigami_n256_so", 3, 256, True, ishigami, a=a, b=b),
        salib_case("ishigami_n256_fo", 3, 256, False, ishigami, a=a, b=b),
        salib_case("gfunction_d5_n64_so", 5, 64, True,
                   lambda x: g_function(x, g_a), g_a=floats(g_a)),
    ]
    ref = {
        "generated_by": GENERATED_BY,
        "versions": ver,
        "conventions": (
            "SALib.sample.sobol.sample(problem, N, calc_second_order, "
            "scramble=False, skip_values=0) with unit bounds; "
            "SALib.analyze.sobol.analyze(problem, Y, calc_second_order, "
            "num_resamples=1000, conf_level=0.95, seed=1). Ishigami inputs "
            "are scaled u*(2*pi) + (-pi). S2 rows hold S2[j, j+1..D-1]."
        ),
        "cases": cases,
    }
    with open(os.path.join(OUT, "salib_sobol.json"), "w") as f:
        json.dump(ref, f, separators=(",", ":"))
        f.write("\n")


if __name__ == "__main__":
    main()
