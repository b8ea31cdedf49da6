"""`gazeprompt norm-stats` against an independent numpy computation of openpi's statistics:
mean/std equal numpy's (population) to 1e-5; q01/q99 equal a numpy implementation of openpi's
running-histogram method to within one histogram bin (the method's own resolution; it is
path-dependent, so no closer bound to the exact quantiles holds for small ranges); with openpi's ALOHA transforms
(action chunks of 50, adapt_to_pi, DeltaActions 6,-1,6,-1) as well as on the raw columns."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

BIN = Path(os.environ.get("GP_BIN_DIR", "build/bin"))
BINS = 5000


def run(*args, ok=True):
    res = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    if ok:
        assert res.returncode == 0, f"{args}: {res.stderr}"
    return res


class HistStats:
    """openpi RunningStats' method written with numpy's histogram/searchsorted."""

    def __init__(self):
        self.n = 0

    def update(self, rows):
        rows = np.asarray(rows, np.float64)
        if self.n == 0:
            self.lo, self.hi = rows.min(0), rows.max(0)
            self.hist = np.zeros((rows.shape[1], BINS))
            self.edges = [np.linspace(self.lo[i] - 1e-10, self.hi[i] + 1e-10, BINS + 1) for i in range(rows.shape[1])]
        else:
            lo, hi = np.minimum(self.lo, rows.min(0)), np.maximum(self.hi, rows.max(0))
            if (lo < self.lo).any() or (hi > self.hi).any():
                self.lo, self.hi = lo, hi
                for i in range(rows.shape[1]):
                    new = np.linspace(self.lo[i] - 1e-10, self.hi[i] + 1e-10, BINS + 1)
                    self.hist[i], _ = np.histogram(self.edges[i][:-1], bins=new, weights=self.hist[i])
                    self.edges[i] = new
        self.n += len(rows)
        for i in range(rows.shape[1]):
            self.hist[i] += np.histogram(rows[:, i], bins=self.edges[i])[0]

    def quantile(self, q):
        return np.array([e[np.searchsorted(np.cumsum(h), q * self.n)] for h, e in zip(self.hist, self.edges)])


FLIP = np.array([1, -1, -1, 1, 1, 1, 1, 1, -1, -1, 1, 1, 1, 1])


def to_angular(v):
    v = v * (0.05800 - 0.01844) + 0.01844
    v = np.arcsin(np.clip((0.022**2 + v**2 - 0.036**2) / (2 * 0.022 * v), -1, 1))
    return (v - 0.4) / (1.5 - 0.4)


def from_angular_inv(v):
    v = v * (1.4910 + 0.6213) - 0.6213
    return (v - 0.4) / (1.5 - 0.4)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    root = tmp_path_factory.mktemp("ns") / "sim"
    run(BIN / "gazeprompt", "sim", "--out", root, "--tasks", "t5,t6", "--episodes-per-task", "1", "--size", "64", "--quiet")
    frames = [pq.read_table(p).to_pandas() for p in sorted(root.glob("data/**/*.parquet"))]
    return root, frames


def reference(frames, horizon, adapt, delta):
    st, ac = HistStats(), HistStats()
    all_s, all_a = [], []
    for df in frames:
        for _, ep in df.groupby("episode_index", sort=True):
            s = np.stack(ep["observation.state"].to_numpy()).astype(np.float64)
            a = np.stack(ep["action"].to_numpy()).astype(np.float64)
            for t in range(len(s)):
                state = s[t].copy()
                chunk = a[np.minimum(np.arange(t, t + horizon), len(a) - 1)].copy()
                if adapt:
                    state = FLIP * state
                    state[[6, 13]] = to_angular(state[[6, 13]])
                    chunk = FLIP * chunk
                    chunk[:, [6, 13]] = from_angular_inv(chunk[:, [6, 13]])
                if delta:
                    mask = np.array([True] * 6 + [False] + [True] * 6 + [False])
                    chunk[:, :14] -= np.where(mask, state[:14], 0)[None, :]
                st.update(state[None, :])
                ac.update(chunk)
                all_s.append(state)
                all_a.append(chunk)
    return st, ac, np.stack(all_s), np.concatenate(all_a)


@pytest.mark.parametrize("horizon,adapt,delta", [(1, False, False), (50, True, True), (50, False, True)])
def test_norm_stats_match_numpy(sim, tmp_path, horizon, adapt, delta):
    root, frames = sim
    out = tmp_path / "assets/pi0_cfg/local/sim/norm_stats.json"  # where openpi looks; made on the way
    args = [BIN / "gazeprompt", "norm-stats", "--dataset", root, "--out", out, "--action-horizon", horizon]
    if adapt:
        args.append("--aloha-adapt-to-pi")
    if delta:
        args += ["--delta-actions", "6,-1,6,-1"]
    run(*args)
    doc = json.loads(out.read_text())
    assert list(doc) == ["norm_stats"] and list(doc["norm_stats"]) == ["state", "actions"]
    st, ac, S, A = reference(frames, horizon, adapt, delta)
    for key, hs, X in [("state", st, S), ("actions", ac, A)]:
        got = {k: np.array(v) for k, v in doc["norm_stats"][key].items()}
        assert list(doc["norm_stats"][key]) == ["mean", "std", "q01", "q99"]
        np.testing.assert_allclose(got["mean"], X.mean(0), rtol=1e-5, atol=1e-5, err_msg=key)
        np.testing.assert_allclose(got["std"], X.std(0), rtol=1e-5, atol=1e-5, err_msg=key)
        width = (X.max(0) - X.min(0)) / BINS + 1e-9
        for q, name in [(0.01, "q01"), (0.99, "q99")]:
            assert (np.abs(got[name] - hs.quantile(q)) <= width + 1e-9).all(), (key, name, got[name] - hs.quantile(q))
            assert (got[name] >= X.min(0) - 1e-9).all() and (got[name] <= X.max(0) + 1e-9).all(), (key, name)
        assert (got["q01"] <= got["q99"]).all(), key


def test_norm_stats_bad_input(sim, tmp_path):
    root, _ = sim
    res = run(BIN / "gazeprompt", "norm-stats", "--dataset", root, "--out", tmp_path / "x.json", "--state-key", "nope", ok=False)
    assert res.returncode == 1 and "no feature 'nope'" in res.stderr
    res = run(BIN / "gazeprompt", "norm-stats", "--dataset", root, "--out", tmp_path / "x.json", "--delta-actions", "6,x", ok=False)
    assert res.returncode == 1 and "--delta-actions" in res.stderr
    assert not (tmp_path / "x.json").exists()
