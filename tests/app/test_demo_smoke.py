# The README's main command on a very small setting: every stage runs, summary.json has the
# shape the issue fixes, the exit status agrees with the checks, and --eval-only reproduces the
# figures from the saved run, and a second run from scratch gives the same figures. (Accuracy needs the defaults: see docs/predictor.md#demo-status.)
import json
import os
import subprocess

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")


def demo(out, *extra):
    return subprocess.run([BIN, "demo", "--out", str(out), "--episodes-per-task", "3", "--epochs", "1",
                           "--head-width", "32", "--batch", "16", *extra],
                          capture_output=True, text=True, timeout=900)


def test_demo_small(tmp_path):
    out = tmp_path / "demo"
    r = demo(out)
    assert r.returncode in (0, 2), r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert set(s["tasks"]) == {"t1", "t2", "t3", "t4", "t5", "t6"}
    for t in s["tasks"].values():
        assert set(t) == {"l2_2160", "baseline_center_l2_2160", "baseline_mean_l2_2160", "threshold_l2_2160",
                          "ratio", "n_frames"}
        assert all(v > 0 for v in t.values())
        assert t["threshold_l2_2160"] == 0.5 * min(t["baseline_center_l2_2160"], t["baseline_mean_l2_2160"])
        assert abs(t["ratio"] - t["l2_2160"] / t["threshold_l2_2160"]) < 1e-12
    # Scored on the test episodes only: disjoint from what trained and what selected; the EMA
    # alpha is the one chosen on validation and recorded in the run.
    run = json.loads((out / "run" / "run.json").read_text())
    split = run["split"]
    assert s["split"] == "test" and s["test_episodes"] == split["test"] and len(split["test"]) == 6
    assert not set(split["test"]) & (set(split["train"]) | set(split["val"]))
    assert s["ema_alpha"] == run["readout"]["ema_alpha"] and s["readout"] == run["readout"]
    assert {e["episode"] for e in s["t1_swap_episodes"]} <= set(split["test"])
    assert f"alpha {s['ema_alpha']:.1f} chosen on validation" in r.stdout
    assert 0.0 <= s["t1_swap_rate"] <= 1.0 and s["t1_swap_frames"] > 0
    hits = "".join(e["hits"] for e in s["t1_swap_episodes"])
    assert len(hits) == s["t1_swap_frames"] and set(hits) <= {"0", "1"}
    assert abs(hits.count("1") / len(hits) - s["t1_swap_rate"]) < 1e-9
    assert s["pass"] == all(c["pass"] for c in s["checks"])
    assert (r.returncode == 0) == s["pass"]
    assert "overall: " + ("PASS" if s["pass"] else "FAIL") in r.stdout
    assert set(s["stage_seconds"]) == {"suite", "features", "training", "readout_selection", "evaluation",
                                       "precision_check"}
    assert all(v >= 0 for v in s["stage_seconds"].values())
    # bf16 against fp32 streaming: measured where the CPU has fast bf16, null elsewhere.
    agree = s["bf16_agreement"]
    if agree is not None:
        assert agree["frames"] > 0 and 0 <= agree["within_1px"] <= agree["frames"]
        assert abs(agree["fraction"] - agree["within_1px"] / agree["frames"]) < 1e-9
        assert agree["met"] == (agree["fraction"] >= agree["target"]) and "bf16" in agree["kernels"]
        assert ("target >= 99%: " + ("met" if agree["met"] else "NOT met")) in r.stdout
    assert run["optim"]["instruction_contrast"] == 2.0
    info = json.loads((out / "dataset" / "meta" / "info.json").read_text())
    assert info["features"]["observation.images.cam_high"]["info"]["video.codec"] == "h264"
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<svg" in html
    # Deterministic from scratch: a second run into a fresh folder gives the same figures to the
    # last digit (same machine and thread count; docs/predictor.md Demo status).
    fresh = tmp_path / "demo_again"
    r2 = demo(fresh)
    assert r2.returncode == r.returncode, r2.stderr
    s_fresh = json.loads((fresh / "summary.json").read_text())
    for key in ("tasks", "t1_swap_rate", "t1_swap_episodes", "readout", "ema_alpha", "checks", "test_episodes",
                "bf16_agreement"):
        assert s_fresh[key] == s[key], key
    again = demo(out, "--eval-only")
    assert again.returncode == r.returncode, again.stderr
    s2 = json.loads((out / "summary.json").read_text())
    assert s2["tasks"] == s["tasks"] and s2["t1_swap_rate"] == s["t1_swap_rate"]
    # `gazeprompt eval --split test` gives the demo's figures.
    test_json = tmp_path / "test.json"
    subprocess.run([BIN, "eval", "--dataset", str(out / "dataset"), "--predictor", str(out / "run"), "--no-samples",
                    "--split", "test", "--json", str(test_json)], check=True, capture_output=True, timeout=600)
    ev_test = json.loads(test_json.read_text())
    assert ev_test["split"] == "test" and ev_test["ema_alpha"] == s["ema_alpha"]
    for task, t in s["tasks"].items():
        assert ev_test["tasks"][task]["l2_2160"] == t["l2_2160"], task

    # Per-frame CSV of `gazeprompt eval`: one row per validation frame, errors averaging to eval.json.
    csv_path, json_path = tmp_path / "frames.csv", tmp_path / "eval.json"
    subprocess.run([BIN, "eval", "--dataset", str(out / "dataset"), "--predictor", str(out / "run"), "--no-samples",
                    "--json", str(json_path), "--per-frame", str(csv_path)], check=True, capture_output=True, timeout=600)
    ev = json.loads(json_path.read_text())
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "episode,task,frame,gaze_x,gaze_y,pred_x,pred_y,raw_x,raw_y,err_px,confidence"
    rows = [line.split(",") for line in lines[1:]]
    assert len(rows) == sum(t["n_frames"] for t in ev["tasks"].values())
    for task, t in ev["tasks"].items():
        errs = [float(r[9]) for r in rows if r[1] == task]
        assert len(errs) == t["n_frames"]
        assert abs(sum(errs) / len(errs) - t["l2_224"]) < 1e-2, task  # the suite is stored at 224
    # eval.json's confidence bins hold the CSV's frames binned by confidence (the CSV rounds the
    # confidence to 6 decimals, so a frame at a bin edge may land next door).
    conf = [float(r[10]) for r in rows]
    assert all(0.0 <= c <= 1.0 for c in conf)
    bins = ev["confidence_bins"]
    assert sum(b["n_frames"] for b in bins) == len(rows)
    for b in bins:
        inside = [float(r[9]) for r, c in zip(rows, conf) if b["lo"] <= c < b["hi"] or (b["hi"] == 1.0 and c == 1.0)]
        assert abs(len(inside) - b["n_frames"]) <= 2, b
        if len(inside) >= 20:
            assert abs(sum(inside) / len(inside) * 2160 / 224 - b["l2_2160"]) < 0.05 * b["l2_2160"] + 1, b
    print("confidence bins:", [(b["lo"], b["n_frames"], b["l2_2160"]) for b in bins])


def test_demo_rejects_an_unknown_codec(tmp_path):
    r = demo(tmp_path / "codec", "--codec", "vp9")
    assert r.returncode != 0 and "--codec must be av1 or h264, got 'vp9'" in r.stderr
    assert not (tmp_path / "codec" / "dataset").exists()


def test_demo_eval_only_needs_a_run(tmp_path):
    r = demo(tmp_path / "empty", "--eval-only")
    assert r.returncode != 0 and "--eval-only needs a trained run" in r.stderr
