"""Reference for `gazeprompt bench runtime`: the same streaming gaze predictor written plainly in
PyTorch + transformers, with the same rolling cache, at the ViT-B/16 shape with random weights.

Per step: uint8 HWC frame -> float, CLIP mean/std -> transformers CLIPVisionModel (ViT-B/16,
last_hidden_state without CLS) -> head.condition_frame -> rolling cache of N=3 conditioned
frames -> head.fuse_and_decode -> softmax -> 3x3 soft-argmax around the peak -> EMA 0.2. The
instruction goes through CLIPTextModel once, before timing. The head mirrors
src/model/predictor.h layer for layer (projections to 256, pre-LN cross-attention block with
an FFN, temporal embedding, 2 pre-LN fusion layers, final LN, 4 ConvTranspose2d(k2,s2)+GELU
stages 256->128->64->32->16, 3x3 conv to 1 channel).

  python bench/runtime_ref.py [threads] [device] [dtype]
      device: cpu | cuda; dtype: fp32 | bf16 (default: bf16 on cuda, fp32 on cpu). On the CPU,
      bf16 is plain PyTorch eager in bfloat16 (oneDNN matmuls, AMX where the CPU has it).

Prints one JSON line in the harness's format (ns per step)."""

import json
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from transformers import CLIPTextConfig, CLIPTextModel, CLIPVisionConfig, CLIPVisionModel

D, N, HEADS, FFN = 256, 3, 4, 1024
MEAN = torch.tensor([0.48145466, 0.4578275, 0.40821073]).view(1, 3, 1, 1)
STD = torch.tensor([0.26862954, 0.26130258, 0.27577711]).view(1, 3, 1, 1)


class Attention(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.q, self.k, self.v, self.out = (nn.Linear(dim, dim) for _ in range(4))

    def forward(self, x, kv, key_mask=None):
        b, tq, _ = x.shape
        tk = kv.shape[1]
        q = self.q(x).view(b, tq, HEADS, -1).transpose(1, 2)
        k = self.k(kv).view(b, tk, HEADS, -1).transpose(1, 2)
        v = self.v(kv).view(b, tk, HEADS, -1).transpose(1, 2)
        mask = None if key_mask is None else key_mask[:, None, None, :]
        o = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        return self.out(o.transpose(1, 2).reshape(b, tq, -1))


def ffn(dim, hidden):
    return nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))


class Head(nn.Module):
    def __init__(self, dv=768, dt=512):
        super().__init__()
        self.vision_proj, self.text_proj = nn.Linear(dv, D), nn.Linear(dt, D)
        self.cross = Attention(D)
        self.ln_q, self.ln_kv, self.ln_f = nn.LayerNorm(D), nn.LayerNorm(D), nn.LayerNorm(D)
        self.cross_ffn = ffn(D, FFN)
        self.temporal = nn.Parameter(torch.randn(N, D) * 0.02)
        self.self_attn = nn.ModuleList(Attention(D) for _ in range(2))
        self.ln_attn = nn.ModuleList(nn.LayerNorm(D) for _ in range(2))
        self.ln_ffn = nn.ModuleList(nn.LayerNorm(D) for _ in range(2))
        self.self_ffn = nn.ModuleList(ffn(D, FFN) for _ in range(2))
        self.final_ln = nn.LayerNorm(D)
        layers, cin = [], D
        for c in (128, 64, 32, 16):
            layers += [nn.ConvTranspose2d(cin, c, 2, stride=2), nn.GELU()]
            cin = c
        layers.append(nn.Conv2d(cin, 1, 3, padding=1))
        self.up = nn.Sequential(*layers)

    def condition_frame(self, vision_tokens, text_tokens, text_mask):
        x = self.vision_proj(vision_tokens[:, 1:])  # [B,196,D]
        t = self.text_proj(text_tokens)  # [B,T,D]
        x = x + self.cross(self.ln_q(x), self.ln_kv(t), text_mask)
        return x + self.cross_ffn(self.ln_f(x))

    def fuse_and_decode(self, frames):  # [B,N,196,D]
        b = frames.shape[0]
        x = (frames + self.temporal[None, :, None, :]).reshape(b, N * 196, D)
        for attn, ln_a, ln_f, f in zip(self.self_attn, self.ln_attn, self.ln_ffn, self.self_ffn):
            h = ln_a(x)
            x = x + attn(h, h)
            x = x + f(ln_f(x))
        x = self.final_ln(x)[:, -196:]  # the newest frame
        x = x.transpose(1, 2).reshape(b, D, 14, 14)
        return self.up(x)[:, 0]  # [B,224,224]


def soft_argmax_3x3(p, g=224):
    r, c = divmod(int(np.argmax(p)), g)
    ys, xs = slice(max(r - 1, 0), min(r + 2, g)), slice(max(c - 1, 0), min(c + 2, g))
    w = p.reshape(g, g)[ys, xs]
    yy, xx = np.mgrid[ys, xs]
    s = w.sum()
    return float(((xx + 0.5) * w).sum() / s), float(((yy + 0.5) * w).sum() / s)


def main():
    threads = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1] != "0" else torch.get_num_threads()
    device = sys.argv[2] if len(sys.argv) > 2 else "cpu"
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    dtype_name = sys.argv[3] if len(sys.argv) > 3 else ("bf16" if device == "cuda" else "fp32")
    if dtype_name not in ("fp32", "bf16"):
        sys.exit(f"runtime_ref.py: dtype must be fp32 or bf16, got {dtype_name!r}")
    dtype = torch.bfloat16 if dtype_name == "bf16" else torch.float32
    vcfg = CLIPVisionConfig(hidden_size=768, intermediate_size=3072, num_hidden_layers=12, num_attention_heads=12,
                            image_size=224, patch_size=16, hidden_act="quick_gelu")
    tcfg = CLIPTextConfig(hidden_size=512, intermediate_size=2048, num_hidden_layers=12, num_attention_heads=8,
                          hidden_act="quick_gelu")
    vision = CLIPVisionModel(vcfg).eval().to(device, dtype)
    text = CLIPTextModel(tcfg).eval().to(device, dtype)
    head = Head().eval().to(device, dtype)
    mean, std = MEAN.to(device), STD.to(device)
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (224, 224, 3), dtype=np.uint8) for _ in range(8)]
    with torch.inference_mode():
        ids = torch.tensor([[49406, 1000, 2000, 3000, 4000, 5000, 6000, 7000, 8000, 49407]], device=device)
        text_tokens = text(input_ids=ids).last_hidden_state  # once per instruction
        text_mask = torch.ones(ids.shape, dtype=torch.bool, device=device)
        cache, ema = [], None

        def step(frame):
            nonlocal ema
            x = torch.from_numpy(frame).to(device).permute(2, 0, 1)[None].float().div(255.0)
            x = ((x - mean) / std).to(dtype)
            tokens = vision(pixel_values=x).last_hidden_state  # [1,197,768]
            cond = head.condition_frame(tokens, text_tokens, text_mask)  # [1,196,D]
            if not cache:
                cache.extend([cond] * N)
            else:
                cache.pop(0)
                cache.append(cond)
            logits = head.fuse_and_decode(torch.stack(cache, 1))
            p = torch.softmax(logits.flatten(1).float(), 1).cpu().numpy()[0]
            g = soft_argmax_3x3(p)
            ema = g if ema is None else (0.2 * g[0] + 0.8 * ema[0], 0.2 * g[1] + 0.8 * ema[1])
            return ema

        for i in range(3):
            step(frames[i])
        reps = []
        k = 3
        for _ in range(7):  # like the harness: each repetition loops for >= 0.2 s
            n, t0 = 0, time.perf_counter()
            while True:
                step(frames[k % len(frames)])
                k += 1
                n += 1
                if time.perf_counter() - t0 >= 0.2:
                    break
            reps.append((time.perf_counter() - t0) / n * 1e9)
    reps.sort()
    print(json.dumps({"name": f"runtime_ref/step_vitb16_{device}_{dtype_name}",
                      "unit": "ns", "min": reps[0], "median": reps[len(reps) // 2], "max": reps[-1], "n": len(reps),
                      "torch_threads": threads, "torch": torch.__version__, "implementation": "pytorch+transformers"}))


if __name__ == "__main__":
    main()
