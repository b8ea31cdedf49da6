"""Helpers for Python tests that drive the built `gazeprompt` binary (GP_BIN_DIR)."""
import os
import subprocess
from pathlib import Path

BIN = Path(os.environ.get("GP_BIN_DIR", "build/bin")) / "gazeprompt"


def gp(*args, ok=True):
    """Runs `gazeprompt ARGS`; with ok, asserts it exited 0 (the message shows stderr's tail)."""
    res = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    if ok:
        assert res.returncode == 0, f"{args}: {res.stderr[-3000:]}"
    return res


def frame_hashes(mp4):
    """Per-frame MD5 of the decoded RGB frames of an MP4 (ffmpeg's framemd5)."""
    out = subprocess.run(["ffmpeg", "-v", "error", "-i", str(mp4), "-pix_fmt", "rgb24", "-f", "framemd5", "-"],
                         capture_output=True, text=True, check=True).stdout
    return [line.split(",")[-1].strip() for line in out.splitlines() if line and not line.startswith("#")]


def files(root):
    """Relative paths of every file under root, sorted."""
    root = Path(root)
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file())


def feature_tokens(path):
    """(frames, tokens) of a feature-cache episode file (train/feature_cache.h)."""
    import torch

    p = dict(torch.jit.load(str(path)).named_parameters())
    return p["frames"], p["tokens"]
