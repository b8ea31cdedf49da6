# labels: unit
"""The datatrove pipeline of scripts/datatrove_gazeprompt.py (convert + features per rank, then
`gazeprompt merge`) on a LocalPipelineExecutor with 2 workers, one worker's gazeprompt process
SIGKILLed mid-run and the pipeline rerun, against an uninterrupted 1-process run of the same
pipeline: the merged dataset equal byte for byte (every file), the merged feature cache equal
to tolerance (same frames, tokens within 1e-3; float16 values, in practice identical)."""
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "support"))
from gp_cli import feature_tokens, files  # noqa: E402

BIN = os.path.abspath(os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt"))
SRC = os.environ.get("GP_SOURCE_DIR", ".")
SCRIPT = os.path.join(SRC, "scripts", "datatrove_gazeprompt.py")
DT_PYTHON = os.environ.get("GP_PYTHON_DATATROVE", "")


def pipeline(dataset, work, tasks, workers):
    return [DT_PYTHON, SCRIPT, "--dataset", str(dataset), "--work", str(work), "--tasks", str(tasks),
            "--workers", str(workers), "--binary", BIN]


def find_process(*needles):
    """pid of a running process whose argv contains every needle, or None."""
    for d in pathlib.Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if argv and argv[0].endswith(b"gazeprompt") and all(n.encode() in argv for n in needles):
            return int(d.name)
    return None


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    if not DT_PYTHON:
        msg = "no GP_PYTHON_DATATROVE (scripts/setup.sh's datatrove environment)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    root = tmp_path_factory.mktemp("dt")
    ds = root / "suite"
    subprocess.run([BIN, "sim", "--out", str(ds), "--tasks", "t1,t2", "--episodes-per-task", "2", "--size", "64",
                    "--fps", "5", "--quiet"], check=True, capture_output=True)
    return ds


def test_killed_worker_rerun_equals_one_process(dataset, tmp_path):
    ref = tmp_path / "ref"
    subprocess.run(pipeline(dataset, ref, 1, 1), check=True, capture_output=True, timeout=600)

    work = tmp_path / "two"
    p = subprocess.Popen(pipeline(dataset, work, 2, 2), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    killed = None
    deadline = time.monotonic() + 300
    while killed is None and p.poll() is None and time.monotonic() < deadline:
        killed = find_process("features", "--shard", "1/2")
        if killed is None:
            time.sleep(0.01)
            continue
        # Let it write a part of its cache first (its first episode file), at most 2 s.
        part = work / "shards" / "features" / "shard-00001"
        until = time.monotonic() + 2
        while time.monotonic() < until and not any(part.glob("*/ep*.pt")):
            time.sleep(0.01)
        try:
            os.kill(killed, signal.SIGKILL)
        except ProcessLookupError:
            pytest.fail("rank 1's features finished before it could be killed; use a larger dataset")
    rc = p.wait(timeout=600)
    assert killed is not None, "rank 1's `gazeprompt features` never ran"
    assert rc != 0, "the pipeline succeeded although a rank was killed"
    assert not (work / "dataset").exists() and not (work / "features").exists(), "merged after a failed rank"
    assert not (work / "logs" / "shards" / "completions" / "00001").exists()

    rerun = subprocess.run(pipeline(dataset, work, 2, 2), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-3000:]

    # Datasets: every file byte for byte.
    a, b = ref / "dataset", work / "dataset"
    assert files(a) == files(b)
    for f in files(a):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f"{f} differs"
    info = subprocess.run([BIN, "info", "--check", str(b)], capture_output=True, text=True)
    assert info.returncode == 0, info.stdout
    assert "episodes:  4" in info.stdout

    # Features: the same episode files, same frames, tokens to tolerance.
    fa, fb = ref / "features", work / "features"
    pts = [f for f in files(fa) if f.suffix == ".pt"]
    assert len(pts) == 4 and pts == [f for f in files(fb) if f.suffix == ".pt"]
    for f in pts:
        frames_a, tokens_a = feature_tokens(fa / f)
        frames_b, tokens_b = feature_tokens(fb / f)
        assert torch.equal(frames_a, frames_b)
        assert tokens_a.shape == tokens_b.shape and tokens_a.shape[0] > 0
        assert (tokens_a.float() - tokens_b.float()).abs().max().item() <= 1e-3, f
