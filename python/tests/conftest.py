"""Shared fixtures: the `rocs` command line, whose outputs the package must reproduce exactly.

The binary is `$ROCS_BIN`, or `target/release/rocs` of this repository (`cargo build --release`).
A missing binary fails the tests that need it; it never skips them.
"""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

# A three-variable study space shared by the batch and study tests.
SPACE = """
[[parameter]]
path = "rail.bending_stiffness"
name = "EI"
range_pct = 20
[[parameter]]
path = "pantograph.masses[0]"
name = "m1"
range_pct = 20
[[parameter]]
path = "pantograph.stiffnesses[0]"
name = "k1"
range_pct = 20
"""


@pytest.fixture(scope="session")
def rocs_bin():
    path = pathlib.Path(os.environ.get("ROCS_BIN", REPO / "target" / "release" / "rocs"))
    if not path.is_file():
        pytest.fail(f"rocs binary not found at {path}: run `cargo build --release` or set ROCS_BIN")
    return path


@pytest.fixture(scope="session")
def cli(rocs_bin):
    """Runs `rocs ARGS…`; returns the completed process (stdout, stderr, returncode)."""

    def run(*args, expect=0):
        p = subprocess.run(
            [str(rocs_bin), *map(str, args)], capture_output=True, text=True, timeout=600
        )
        assert p.returncode == expect, f"rocs {' '.join(map(str, args))}: {p.returncode}\n{p.stderr}"
        return p

    return run


def cli_error(stderr):
    """The message of a CLI error: from `error: ` (at the start of a line) to the end."""
    start = 0 if stderr.startswith("error: ") else stderr.find("\nerror: ") + 1
    assert stderr[start:].startswith("error: "), stderr
    return stderr[start + len("error: ") :].rstrip("\n")
