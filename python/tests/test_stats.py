"""gazeprompt.stats against the paper's figures and against `gazeprompt stats` on the same CSV."""

import json
import math

import pytest

import gazeprompt as gp
from gazeprompt import stats
from conftest import cli, cli_error

CSV = """method,task,success,stage
vanilla,T1,0,2
vanilla,T1,1,6
vanilla,T1,0,1
vanilla,T2,1,3
vanilla,T2,0,0
gaze-prompt,T1,1,6
gaze-prompt,T1,1,6
gaze-prompt,T1,0,3
gaze-prompt,T2,1,3
gaze-prompt,T2,1,3
"""


def test_paper_figures():
    low, high = stats.wilson(26, 50)
    assert round(low, 4) == 0.3851 and round(high, 4) == 0.6520
    assert stats.fisher_exact(19, 50, 6, 50) == pytest.approx(0.004951448014685407, abs=1e-12)  # paper: 0.005
    assert stats.headroom_gain(0.6, 0.5) == pytest.approx(0.2)
    with pytest.raises(gp.UserError):
        stats.wilson(3, 0)
    with pytest.raises(gp.UserError):
        stats.fisher_exact(5, 3, 1, 3)


def nan_to_none(x):
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: nan_to_none(v) for k, v in x.items()}
    if isinstance(x, list):
        return [nan_to_none(v) for v in x]
    return x


def test_rollout_table_is_the_clis(tmp_path):
    path = tmp_path / "rollouts.csv"
    path.write_text(CSV)
    want = json.loads(cli("stats", "--rollouts", path, "--baseline", "vanilla", "--json").stdout)
    got = stats.rollout_table(path, baseline="vanilla")
    assert nan_to_none(got) == want
    assert got["rates"] and got["comparisons"] and got["stages"]
    assert stats.rollout_table(str(path), "vanilla", text=True) == cli("stats", "--rollouts", path, "--baseline",
                                                                       "vanilla").stdout
    rows = [line.split(",") for line in CSV.strip().splitlines()[1:]]
    as_tuples = [(m, t, int(s), int(st)) for m, t, s, st in rows]
    assert nan_to_none(stats.rollout_table(as_tuples, "vanilla")) == want
    as_dicts = [{"method": m, "task": t, "success": s, "stage": st} for m, t, s, st in as_tuples]
    assert nan_to_none(stats.rollout_table(as_dicts, "vanilla")) == want


def test_rollout_table_errors_are_the_clis(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("method,task,success\nvanilla,T1,2\n")
    msg = cli_error("stats", "--rollouts", bad)
    with pytest.raises(gp.UserError) as e:
        stats.rollout_table(bad)
    assert str(e.value) == msg and "success" in msg
    good = tmp_path / "good.csv"
    good.write_text(CSV)
    msg = cli_error("stats", "--rollouts", good, "--baseline", "nobody")
    with pytest.raises(gp.UserError) as e:
        stats.rollout_table(good, baseline="nobody")
    assert str(e.value) == msg
    with pytest.raises(ValueError, match="success"):
        stats.rollout_table([("a", "T1", 2)])
