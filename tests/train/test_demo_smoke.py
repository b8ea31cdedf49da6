# The README's main command on a very small setting: every stage runs, summary.json has the
# shape the issue fixes, the exit status agrees with the checks, and --eval-only reproduces the
# figures from the saved run. (Accuracy needs the defaults: see docs/predictor.md#demo-status.)
import json
import os
import subprocess

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")


def demo(out, *extra):
    return subprocess.run([BIN, "demo", "--out", str(out), "--episodes-per-task", "2", "--epochs", "1",
                           "--head-width", "32", "--batch", "16", *extra],
                          capture_output=True, text=True, timeout=900)


def test_demo_small(tmp_path):
    out = tmp_path / "demo"
    r = demo(out)
    assert r.returncode in (0, 2), r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert set(s["tasks"]) == {"t1", "t2", "t3", "t4", "t5", "t6"}
    for t in s["tasks"].values():
        assert set(t) == {"l2_2160", "baseline_center_l2_2160", "baseline_mean_l2_2160"}
        assert all(v > 0 for v in t.values())
    assert 0.0 <= s["t1_swap_rate"] <= 1.0 and s["t1_swap_frames"] > 0
    hits = "".join(e["hits"] for e in s["t1_swap_episodes"])
    assert len(hits) == s["t1_swap_frames"] and set(hits) <= {"0", "1"}
    assert abs(hits.count("1") / len(hits) - s["t1_swap_rate"]) < 1e-9
    assert s["pass"] == all(c["pass"] for c in s["checks"])
    assert (r.returncode == 0) == s["pass"]
    assert "overall: " + ("PASS" if s["pass"] else "FAIL") in r.stdout
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<svg" in html
    again = demo(out, "--eval-only")
    assert again.returncode == r.returncode, again.stderr
    s2 = json.loads((out / "summary.json").read_text())
    assert s2["tasks"] == s["tasks"] and s2["t1_swap_rate"] == s["t1_swap_rate"]


def test_demo_eval_only_needs_a_run(tmp_path):
    r = demo(tmp_path / "empty", "--eval-only")
    assert r.returncode != 0 and "--eval-only needs a trained run" in r.stderr
