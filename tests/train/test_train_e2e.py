# labels: slow
# End to end on a small synthetic suite: gazeprompt sim -> train (tiny encoder) -> eval, and the
# file formats the report engineer reads.
import json
import os
import subprocess

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True)


def test_sim_train_eval(tmp_path):
    ds = tmp_path / "ds"
    run("sim", "--out", str(ds), "--tasks", "t1,t5", "--episodes-per-task", "3", "--quiet")
    r = tmp_path / "run"
    run("train", "--dataset", str(ds), "--out", str(r), "--encoder", "tiny", "--epochs", "2",
        "--lr", "1e-3", "--warmup", "5", "--batch", "16")
    rj = json.loads((r / "run.json").read_text())
    assert rj["encoder"]["kind"] == "tiny" and (r / "encoder" / "model.safetensors").exists()
    lines = [json.loads(l) for l in (r / "metrics.jsonl").read_text().splitlines()]
    assert {"kind", "step", "epoch", "loss", "lr"} <= set(lines[0])
    epochs = [l for l in lines if l["kind"] == "epoch"]
    assert len(epochs) == 2 and {"train_loss", "val_loss", "seconds"} <= set(epochs[0])
    run("eval", "--dataset", str(ds), "--predictor", str(r))
    ev = json.loads((r / "eval.json").read_text())
    assert set(ev["tasks"]) == {"t1", "t5"}
    for t in ev["tasks"].values():
        assert {"n_frames", "l2_2160", "l2_224", "l2_2160_raw", "l2_224_raw",
                "baseline_center_l2_2160", "baseline_mean_l2_2160"} <= set(t)
        assert t["n_frames"] > 0
    samples = json.loads((r / "eval_samples.json").read_text())
    assert samples and all((r / s["image"]).exists() and (r / s["heatmap"]).exists() for s in samples)
    # A second train on the same data reuses the feature cache entirely.
    out = run("train", "--dataset", str(ds), "--out", str(tmp_path / "run2"), "--encoder", "tiny",
              "--epochs", "1", "--batch", "16").stdout
    assert " 0 computed" in out
