"""`gazeprompt rollout`'s error contract (docs/closed-loop.md, Errors and resume): a server that
cannot be reached makes each episode an error row (empty success, the message in `error`), the
run goes on and exits 3; `--on-error stop` ends after the first error row with exit 1; a rerun
against a working server retries exactly the error rows and exits 0; a recorded run refuses an
--out that already has rows."""
import csv
import pathlib
import socket
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from test_closedloop_interop import PolicyServe, gazeprompt_bin  # noqa: E402


def closed_port_url():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    return f"ws://127.0.0.1:{port}"


def rollout(url, out, *extra):
    return subprocess.run([gazeprompt_bin(), "rollout", "--server", url, "--tasks", "t5", "--episodes", "2",
                           "--out", str(out), "--method", "expert", "--quiet", *extra],
                          capture_output=True, text=True, timeout=300)


def rows(out):
    with open(out / "rollouts.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_errors_exit_3_stop_exits_1_and_a_rerun_retries_them(tmp_path):
    down = closed_port_url()
    r = rollout(down, tmp_path / "cont")
    assert r.returncode == 3, r.stdout + r.stderr
    got = rows(tmp_path / "cont")
    assert len(got) == 2 and all(x["success"] == "" and "cannot connect" in x["error"] for x in got), got

    r = rollout(down, tmp_path / "stop", "--on-error", "stop")
    assert r.returncode == 1, r.stdout + r.stderr
    assert len(rows(tmp_path / "stop")) == 1

    server = PolicyServe("expert")
    try:
        r = rollout(server.url, tmp_path / "cont")
        assert r.returncode == 0, r.stdout + r.stderr
        assert "2 episodes run" in r.stdout + r.stderr
        r = rollout(server.url, tmp_path / "cont")  # nothing left to retry
        assert r.returncode == 0 and "0 episodes run" in r.stdout + r.stderr, r.stdout + r.stderr
        final = [x for x in rows(tmp_path / "cont") if x["error"] == ""]
        assert sorted(x["episode"] for x in final) == ["0", "1"] and all(x["success"] for x in final)

        r = rollout(server.url, tmp_path / "cont", "--record", str(tmp_path / "rec"))
        assert r.returncode != 0 and "rows" in r.stderr, r.stdout + r.stderr
        assert not (tmp_path / "rec" / "meta" / "info.json").exists()
    finally:
        assert server.close()
