# labels: unit
"""SIGKILL a `gazeprompt sim` and a `gazeprompt export` at three seeded random points each (up to six
tries where a run finishes before its point), then:
no output that loads as complete (the output directory does not exist, or `info --check`
rejects it) unless the kill came after the final rename, and then every file is there,
a rerun into the same path succeeds, and its result equals an uninterrupted run's (the truth
sidecar / the cue sidecar, byte for byte). The train kill test is tests/train/test_kill_train.py
(label slow)."""
import os
import pathlib
import random
import signal
import subprocess
import time

import pytest

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")
SEED = 1616  # kill points; chosen once, written here
SIM = ["--tasks", "t3,t6", "--episodes-per-task", "2", "--seed", "5", "--codec", "h264", "--quiet"]


def timed(cmd):
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    return time.monotonic() - t0


def kill_at(cmd, seconds):
    """Starts cmd, SIGKILLs it after `seconds`; (True, None) when it was still running then, else
    (False, how long it ran)."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        p.wait(timeout=seconds)
        return False, time.monotonic() - t0
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGKILL)
        p.wait()
        return True, None


def loads_as_complete(path):
    if not path.exists():
        return False
    return subprocess.run([BIN, "info", "--check", str(path)], capture_output=True).returncode == 0


def files_of(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def check_kills(tmp, make_cmd, reference, compare, rng):
    full = timed(make_cmd(reference))
    killed = 0
    for k in range(6):
        if killed == 3:
            break
        out = tmp / f"killed{k}"
        t = rng.uniform(0.1, 0.9) * full
        was_killed, ran = kill_at(make_cmd(out), t)
        if not was_killed:
            # It finished before its kill point (the reference ran at a slower moment of the
            # machine, e.g. beside other tests): a complete output, which the command refuses to
            # overwrite, so there is nothing to rerun; later points are fractions of this run.
            assert loads_as_complete(out)
            compare(reference, out)
            full = min(full, ran)
            continue
        killed += 1
        if loads_as_complete(out):
            # Killed after its final rename (while it exited): then it must be the whole output,
            # every file of an uninterrupted run's, not a partial one that happens to load.
            assert files_of(out) == files_of(reference), f"{out}: partial output loads after SIGKILL at {t:.2f} s"
            compare(reference, out)
            continue
        subprocess.run(make_cmd(out), check=True, capture_output=True, timeout=300)  # the rerun succeeds
        assert loads_as_complete(out)
        compare(reference, out)
    # Each point is a fraction of the fastest uninterrupted run seen, so only a machine's jitter
    # lets a run finish first; most of the six tries must have been real kills.
    assert killed >= 2, f"only {killed} of the runs were still running at their kill point ({full:.2f} s runs)"


def same_file(rel):
    def compare(a, b):
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    return compare


def test_kill_sim(tmp_path):
    check_kills(tmp_path, lambda out: [BIN, "sim", "--out", str(out), *SIM], tmp_path / "reference",
                same_file("meta/sim_truth.json"), random.Random(SEED))


def test_kill_export(tmp_path):
    src = tmp_path / "src"
    subprocess.run([BIN, "sim", "--out", str(src), *SIM], check=True, capture_output=True, timeout=300)
    cmd = lambda out: [BIN, "export", "--dataset", str(src), "--out", str(out), "--cue", "kalman-future", "--quiet"]
    check_kills(tmp_path, cmd, tmp_path / "reference", same_file("meta/gazeprompt_cues.json"), random.Random(SEED + 1))
