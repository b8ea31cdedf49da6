# labels: slow
# The demo's checks on held-out seeds (issue 16): the default seed, on which the demo's training
# settings were chosen, and two seeds picked when this test was written, which no tuning run has
# used. Each seed generates its own suite; each run is scored on its own test episodes, which
# neither training nor selection (best epoch, readout alpha) read. Every check must pass, and the
# per-task ratios (L2 / threshold, < 1 passes) are printed for the docs. About 12 minutes a seed
# on 2 cores.
import json
import os
import subprocess

import pytest

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")
SEEDS = [0, 101, 202]


@pytest.mark.parametrize("seed", SEEDS)
def test_demo_passes_on_seed(tmp_path, seed):
    out = tmp_path / f"demo-{seed}"
    r = subprocess.run([BIN, "demo", "--out", str(out), "--seed", str(seed)], capture_output=True, text=True,
                       timeout=3000)
    s = json.loads((out / "summary.json").read_text())
    ratios = {task: round(t["ratio"], 3) for task, t in s["tasks"].items()}
    print(f"seed {seed}: ratios {ratios}, t1 swap {s['t1_swap_rate']:.3f}, alpha {s['ema_alpha']}, "
          f"{s['seconds']:.0f} s")
    assert s["seed"] == seed and s["split"] == "test"
    failed = [c["detail"].strip() for c in s["checks"] if not c["pass"]]
    assert not failed and r.returncode == 0, (seed, failed, r.stdout[-2000:])
