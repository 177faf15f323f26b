#!/usr/bin/env python3
"""Regenerate tests/reference/filter_butterworth.json from SciPy.

The Rust low-pass filter (`signal::filter`) claims to reproduce
``scipy.signal.butter(order, cutoff_hz, btype='low', fs=fs, output='sos')``
and ``scipy.signal.sosfiltfilt(sos, x)`` with default arguments. This script
records SciPy's answers so the Rust tests can compare against them without
needing Python at test time.

Usage (from the crate root)::

    pip install scipy numpy
    python3 tools/filter_reference.py

The output is deterministic for a given SciPy/NumPy version: the random
component of the test signal comes from ``numpy.random.default_rng`` with a
fixed seed, and every input sample is stored in the JSON, so Rust never
regenerates the signal.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import scipy
import scipy.signal

OUTPUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "reference" / "filter_butterworth.json"

# Filtered cases: (order, cutoff [Hz], sample rate [Hz]).
FILTFILT_CASES = [
    (4, 20.0, 1000.0),
    (4, 20.0, 2000.0),
    (3, 20.0, 500.0),
    (2, 5.0, 200.0),
    (1, 10.0, 200.0),
    (8, 20.0, 1000.0),
]

# Coefficient-only cases: every supported order at cutoffs from far below to
# close to Nyquist, covering odd/even pairing paths in zpk2sos.
SOS_RATES = [
    (20.0, 1000.0),
    (20.0, 2000.0),
    (5.0, 200.0),
    (0.5, 1000.0),
    (123.4, 500.0),
    (450.0, 1000.0),
]

DURATION_S = 2.0
SEED = 50317


def test_signal(fs: float, rng: np.random.Generator) -> np.ndarray:
    """Contact-force-like test signal, ~100 N level.

    Offset 100 N, sines at 3, 17, 45 and 120 Hz (only those below 0.45 fs,
    so nothing aliases), a 40 N step at t = 1 s and Gaussian noise with
    sigma 5 N.
    """
    n = int(round(DURATION_S * fs))
    t = np.arange(n) / fs
    x = np.full(n, 100.0)
    for freq, amp in ((3.0, 30.0), (17.0, 20.0), (45.0, 10.0), (120.0, 5.0)):
        if freq < 0.45 * fs:
            x += amp * np.sin(2.0 * np.pi * freq * t)
    x += np.where(t >= 1.0, 40.0, 0.0)
    x += 5.0 * rng.standard_normal(n)
    return x


def main() -> None:
    rng = np.random.default_rng(SEED)
    filtfilt_cases = []
    for order, cutoff, fs in FILTFILT_CASES:
        sos = scipy.signal.butter(order, cutoff, btype="low", fs=fs, output="sos")
        x = test_signal(fs, rng)
        y = scipy.signal.sosfiltfilt(sos, x)
        filtfilt_cases.append(
            {
                "order": order,
                "cutoff_hz": cutoff,
                "sample_rate_hz": fs,
                "sos": sos.tolist(),
                "signal": x.tolist(),
                "sosfiltfilt": y.tolist(),
            }
        )
    sos_cases = []
    for order in range(1, 9):
        for cutoff, fs in SOS_RATES:
            sos = scipy.signal.butter(order, cutoff, btype="low", fs=fs, output="sos")
            sos_cases.append(
                {"order": order, "cutoff_hz": cutoff, "sample_rate_hz": fs, "sos": sos.tolist()}
            )
    doc = {
        "generated_by": "python3 tools/filter_reference.py — do not edit by hand",
        "scipy_version": scipy.__version__,
        "numpy_version": np.__version__,
        "signal": (
            f"{DURATION_S} s at sample_rate_hz: 100 + 30 sin(2 pi 3 t) + 20 sin(2 pi 17 t)"
            " + 10 sin(2 pi 45 t) + 5 sin(2 pi 120 t) (components >= 0.45 fs dropped)"
            f" + 40 step at t >= 1 s + 5 N(0,1) from numpy default_rng({SEED}), in case order"
        ),
        "filtfilt_cases": filtfilt_cases,
        "sos_cases": sos_cases,
    }
    OUTPUT.parent.mkdir(parents=True, exist_ok=True)
    with OUTPUT.open("w", encoding="utf-8") as f:
        json.dump(doc, f, ensure_ascii=False, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
