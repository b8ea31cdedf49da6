# labels: slow
"""SIGKILL a `gazeprompt train` at three seeded random points after its first checkpoint (so
mid-epoch or mid-validation of a later epoch), then: the run is detectably incomplete (its
checkpoint's epochs_done is short of --epochs; train has no other completion marker, and the
best-so-far model.pt it keeps is by design loadable), and `train --resume` finishes with final
weights (model.pt and the checkpoint's head.pt) byte-identical to an uninterrupted run's.
A kill during checkpoint writing is covered by trainer.cpp resuming from checkpoint.old.
~3 min on a busy 2-core machine (four tiny trainings), hence slow."""
import json
import os
import random
import signal
import subprocess
import time

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")
SEED = 1617  # kill points; chosen once, written here
EPOCHS = 3


def train_cmd(ds, out, cache, *extra):
    return [BIN, "train", "--dataset", str(ds), "--out", str(out), "--cache", str(cache), "--encoder", "tiny",
            "--epochs", str(EPOCHS), "--batch", "16", "--warmup", "1", *extra]


def test_kill_train_then_resume_gives_the_same_weights(tmp_path):
    ds, cache = tmp_path / "ds", tmp_path / "cache"
    subprocess.run([BIN, "sim", "--out", str(ds), "--tasks", "t6", "--episodes-per-task", "2", "--codec", "h264",
                    "--quiet"], check=True, capture_output=True, timeout=300)
    ref = tmp_path / "reference"
    subprocess.run(train_cmd(ds, ref, cache), check=True, capture_output=True, timeout=900)
    epochs = [json.loads(l) for l in (ref / "metrics.jsonl").read_text().splitlines() if '"epoch"' in l]
    epoch_s = max(e["seconds"] for e in epochs if e.get("kind") == "epoch")
    rng = random.Random(SEED)
    killed = 0
    for k in range(3):
        run = tmp_path / f"killed{k}"
        p = subprocess.Popen(train_cmd(ds, run, cache), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 600
        while not (run / "checkpoint" / "state.json").exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 1.5 * epoch_s))
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
            p.wait()
            state_dir = run / "checkpoint" if (run / "checkpoint").exists() else run / "checkpoint.old"
            state = json.loads((state_dir / "state.json").read_text())
            if state["epochs_done"] < EPOCHS:
                killed += 1
        p.wait()
        subprocess.run(train_cmd(ds, run, cache, "--resume"), check=True, capture_output=True, timeout=900)
        for f in ("model.pt", "checkpoint/head.pt"):
            assert (run / f).read_bytes() == (ref / f).read_bytes(), f"{run / f} differs from the uninterrupted run's"
    assert killed >= 2, f"only {killed} of 3 trainings were killed before their last epoch"
