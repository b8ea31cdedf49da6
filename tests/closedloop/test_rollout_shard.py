"""`gazeprompt rollout --shard I/N` and the merge of rollouts.csv files (docs/scale-out.md): three
shards of a 2-task x 2-episode expert run, merged in shard order, hold the rows of the unsharded
run (same episodes, seeds, outcomes; only the wall-clock `seconds` differ); the CSV merge drops
an error row that a later run of the same episode superseded, and refuses two error-free rows of
one episode and a different header, naming the file and line."""
import csv
import pathlib
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from test_closedloop_interop import PolicyServe, gazeprompt_bin  # noqa: E402

HEADER = "method,task,episode,seed,instruction,success,progress,stage,steps,seconds,error"


def rows(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]


def rollout(url, out, *extra):
    res = subprocess.run([gazeprompt_bin(), "rollout", "--server", url, "--tasks", "t5,t6", "--episodes", "2",
                          "--out", str(out), "--method", "expert", "--quiet", *extra],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout


def merge(*args):
    return subprocess.run([gazeprompt_bin(), "merge", *map(str, args)], capture_output=True, text=True, timeout=60)


def test_shards_merge_to_the_unsharded_run(tmp_path):
    policy = PolicyServe("expert")
    try:
        rollout(policy.url, tmp_path / "whole")
        runs = []
        for i in range(3):
            out = rollout(policy.url, tmp_path / f"s{i}", "--shard", f"{i}/3")
            runs.append(int(out.split("rollout: ")[1].split()[0]))
        assert runs == [1, 1, 2]
    finally:
        assert policy.close(), "policy-serve died"
    res = merge("--in", tmp_path / "s0", tmp_path / "s1", tmp_path / "s2", "--out", tmp_path / "merged")
    assert res.returncode == 0, res.stderr
    whole = rows(tmp_path / "whole" / "rollouts.csv")
    assert len(whole) == 4 and all(r["error"] == "" for r in whole)
    assert rows(tmp_path / "merged" / "rollouts.csv") == whole


def test_csv_merge_supersedes_errors_and_refuses_duplicates(tmp_path):
    a, b, c, d = (tmp_path / n for n in ("a.csv", "b.csv", "c.csv", "d.csv"))
    a.write_text(HEADER + "\nexpert,t5,0,7,\"put, it\",,,,,0.1,server unreachable\nexpert,t5,1,8,x,1,1.0,3,40,2.0,\n")
    b.write_text(HEADER + "\nexpert,t5,0,7,\"put, it\",0,0.5,1,60,3.0,\n")
    res = merge("--in", a, b, "--out", tmp_path / "ab.csv")
    assert res.returncode == 0, res.stderr
    assert "1 superseded error rows dropped" in res.stdout
    got = list(csv.DictReader(open(tmp_path / "ab.csv", newline="")))
    assert [(r["episode"], r["success"], r["instruction"]) for r in got] == [("1", "1", "x"), ("0", "0", "put, it")]

    c.write_text(HEADER + "\nexpert,t5,1,8,x,0,0.2,1,60,2.5,\n")
    res = merge("--in", a, c, "--out", tmp_path / "ac.csv")
    assert res.returncode == 1 and f"{c}:2: method expert, task t5, episode 1 was already run without error at {a}:3" in res.stderr
    assert not (tmp_path / "ac.csv").exists()

    d.write_text(HEADER.replace("seconds", "secs") + "\n")
    res = merge("--in", a, d, "--out", tmp_path / "ad.csv")
    assert res.returncode == 1 and f"{d}: header differs" in res.stderr
