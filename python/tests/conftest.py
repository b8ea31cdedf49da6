"""Shared helpers of the Python package's tests (python/tests, registered as ctest tests
python_<file> by python/CMakeLists.txt): the built CLI, a small sim dataset, and the peers of
tests/serve (RecordingUpstream, Proxy) and tests/closedloop (PolicyServe)."""

import os
import pathlib
import subprocess
import sys

import pytest

SOURCE = pathlib.Path(os.environ.get("GP_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BIN = pathlib.Path(os.environ.get("GP_BIN_DIR", "build/bin")) / "gazeprompt"
sys.path.insert(0, str(SOURCE / "tests" / "serve"))


def cli(*args, check=True):
    """Runs the built gazeprompt CLI; returns the CompletedProcess (asserts success when check)."""
    r = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, timeout=600)
    if check:
        assert r.returncode == 0, f"gazeprompt {args}: {r.stdout}\n{r.stderr}"
    return r


def cli_error(command, *args):
    """The message of a failing CLI call ("gazeprompt CMD: error: MESSAGE" -> MESSAGE)."""
    r = cli(command, *args, check=False)
    assert r.returncode != 0, r.stdout
    prefix = f"gazeprompt {command}: error: "
    line = [l for l in r.stderr.splitlines() if l.startswith(prefix)]
    assert line, r.stderr
    return line[-1][len(prefix):]


@pytest.fixture(scope="module")
def sim_dataset(tmp_path_factory):
    """One t6 episode at 224 px (v3.0, h264), as `gazeprompt sim` writes it."""
    d = tmp_path_factory.mktemp("sim") / "sim"
    cli("sim", "--out", d, "--tasks", "t6", "--episodes-per-task", "1", "--codec", "h264", "--quiet")
    return d
