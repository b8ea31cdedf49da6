"""Shared helpers for the CLIP interop tests: random-weight checkpoints made by transformers,
running `gazeprompt encode`, and the relative error used by every parity claim:
    rel_err(a, b) = max|a - b| / max|b|   (b = the transformers reference).
"""
import gzip
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import torch

GP_BIN = Path(os.environ.get("GP_BIN_DIR", "build/bin")) / "gazeprompt"


def rel_err(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-30))


def gp(*args, check=True):
    proc = subprocess.run([str(GP_BIN), *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"gazeprompt {args} failed ({proc.returncode}): {proc.stderr}")
    return proc


def make_clip(vision, text, seed, projection_dim=16):
    from transformers import CLIPConfig, CLIPModel

    cfg = CLIPConfig(text_config=text, vision_config=vision, projection_dim=projection_dim)
    torch.manual_seed(seed)
    model = CLIPModel(cfg).eval()
    # The default init leaves biases at zero and LayerNorms at 1/0; perturb every tensor so the
    # test exercises each weight (and catches a swapped or skipped one).
    with torch.no_grad():
        g = torch.Generator().manual_seed(seed + 1)
        for name, p in model.named_parameters():
            if name == "logit_scale":
                continue
            p.add_(torch.randn(p.shape, generator=g) * (0.05 if p.dim() < 2 else 0.02))
    return model


def bpe_path():
    import open_clip

    return Path(open_clip.__file__).parent / "bpe_simple_vocab_16e6.txt.gz"


def bytes_to_unicode():
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, map(chr, cs)))


def write_hf_tokenizer_files(out_dir):
    """vocab.json + merges.txt for the HF CLIPTokenizer, built from open_clip's merges file."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lines = gzip.open(bpe_path()).read().decode("utf-8").split("\n")
    merges = lines[1 : 49152 - 256 - 2 + 1]
    vocab = list(bytes_to_unicode().values())
    vocab = vocab + [v + "</w>" for v in vocab]
    vocab += ["".join(m.split()) for m in merges]
    vocab += ["<|startoftext|>", "<|endoftext|>"]
    (out_dir / "vocab.json").write_text(json.dumps({t: i for i, t in enumerate(vocab)}), encoding="utf-8")
    (out_dir / "merges.txt").write_text("#version: 0.2\n" + "\n".join(merges) + "\n", encoding="utf-8")
    return out_dir


def load_st(path):
    from safetensors.numpy import load_file

    return load_file(str(path))


def save_st(path, tensors):
    from safetensors.torch import save_file

    save_file({k: v.contiguous() for k, v in tensors.items()}, str(path))
