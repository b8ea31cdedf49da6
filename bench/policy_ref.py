"""Reference for `gazeprompt bench policy`: the closed-loop benchmark's visuomotor policy
written plainly in PyTorch, layer for layer as src/policy/policy_model.h describes it (head:
conv k8/s8 3->32, conv 3x3/s2 32->64, conv 3x3 64->64, GELU after each, learned position
embedding, LayerNorm; text Linear 64->64 + LayerNorm; 4-head language-to-vision attention with
q/k/v/o Linear 64->64; spatial 1x1 conv 64->16 + Linear 3136->256; head keypoints conv 3x3
32->32 on the first conv's 28x28 map + spatial softmax; per wrist conv k8/s8 3->16, conv 3x3/s2
16->32, Linear 1536->128, keypoints conv 3x3 16->16 + spatial softmax; state Linear 14->64;
FiLM Linear 64->192 from the pooled text scaling and shifting the 32-channel first head map and
the 64-channel token map; trunk Linear 832->512->512->140).

Times the same training step (forward, L1 + 0.1 KL, backward, AdamW) at the same batch and
one act() forward on random inputs.

  python bench/policy_ref.py [batch=64] [threads=0]

Prints one JSON line per measurement in the harness's format (ns per op, median of reps)."""

import json
import sys
import time

import torch
import torch.nn.functional as F
from torch import nn

HEAD, WW, WH, PATCH, D, HEADS, H, TW, T = 224, 128, 96, 8, 64, 4, 10, 64, 8
KP, WKP = 32, 16
G = HEAD // (2 * PATCH)


class Policy(nn.Module):
    def __init__(self):
        super().__init__()
        self.head1 = nn.Conv2d(3, 32, PATCH, PATCH)
        self.head2 = nn.Conv2d(32, D, 3, 2, 1)
        self.head3 = nn.Conv2d(D, D, 3, 1, 1)
        self.pos = nn.Parameter(torch.randn(G * G, D) * 0.02)
        self.ln_tokens = nn.LayerNorm(D)
        self.text_proj = nn.Linear(TW, D)
        self.ln_text = nn.LayerNorm(D)
        self.q, self.k, self.v, self.o = (nn.Linear(D, D) for _ in range(4))
        self.spatial = nn.Conv2d(D, 16, 1)
        self.spatial_fc = nn.Linear(16 * G * G, 256)
        cells = (WW // 16) * (WH // 16)
        self.wl1, self.wr1 = nn.Conv2d(3, 16, 8, 8), nn.Conv2d(3, 16, 8, 8)
        self.wl2, self.wr2 = nn.Conv2d(16, 32, 3, 2, 1), nn.Conv2d(16, 32, 3, 2, 1)
        self.wl_fc, self.wr_fc = nn.Linear(32 * cells, 128), nn.Linear(32 * cells, 128)
        self.head_kp = nn.Conv2d(32, KP, 3, 1, 1)
        self.wl_kp, self.wr_kp = nn.Conv2d(16, WKP, 3, 1, 1), nn.Conv2d(16, WKP, 3, 1, 1)
        self.film = nn.Linear(D, 2 * (32 + D))
        nn.init.zeros_(self.film.weight)
        nn.init.zeros_(self.film.bias)
        self.state_fc = nn.Linear(14, D)
        self.fc1 = nn.Linear(D + 256 + 2 * KP + 2 * 128 + 4 * WKP + D + D, 512)
        self.fc2 = nn.Linear(512, 512)
        self.out = nn.Linear(512, H * 14)

    @staticmethod
    def keypoints(f):
        b, c, h, w = f.shape
        p = torch.softmax(f.reshape(b, c, h * w), -1).view(b, c, h, w)
        ex = (p.sum(2) * torch.linspace(-1.0, 1.0, w)).sum(-1)
        ey = (p.sum(3) * torch.linspace(-1.0, 1.0, h)).sum(-1)
        return torch.cat([ex, ey], 1)

    @staticmethod
    def scale(x):
        return (x.float() / 255.0 - 0.5) * 4.0

    def forward(self, head, left, right, state, text, mask):
        b = head.shape[0]
        maskf = mask.float().unsqueeze(-1)
        denom = maskf.sum(1).clamp_min(1.0)
        t = self.ln_text(self.text_proj(text))
        nt, hd = t.shape[1], D // HEADS
        pooled = (t * maskf).sum(1) / denom
        g1, b1, g2, b2 = self.film(pooled).split([32, 32, D, D], 1)
        x1 = F.gelu(self.head1(self.scale(head))) * (1 + g1[:, :, None, None]) + b1[:, :, None, None]
        x = F.gelu(self.head2(x1))
        x = F.gelu(self.head3(x)) * (1 + g2[:, :, None, None]) + b2[:, :, None, None]
        tokens = self.ln_tokens(x.flatten(2).transpose(1, 2) + self.pos)
        n = tokens.shape[1]
        q = self.q(t).view(b, nt, HEADS, hd).transpose(1, 2)
        k = self.k(tokens).view(b, n, HEADS, hd).transpose(1, 2)
        v = self.v(tokens).view(b, n, HEADS, hd).transpose(1, 2)
        attn = torch.softmax(q @ k.transpose(-2, -1) / hd ** 0.5, -1)
        l2v = ((self.o((attn @ v).transpose(1, 2).reshape(b, nt, D))) * maskf).sum(1) / denom
        attention = (attn.mean(1) * maskf).sum(1) / denom
        spatial = F.gelu(self.spatial_fc(F.gelu(self.spatial(x)).flatten(1)))
        l1, r1 = F.gelu(self.wl1(self.scale(left))), F.gelu(self.wr1(self.scale(right)))
        wl = F.gelu(self.wl_fc(F.gelu(self.wl2(l1)).flatten(1)))
        wr = F.gelu(self.wr_fc(F.gelu(self.wr2(r1)).flatten(1)))
        s = F.gelu(self.state_fc(state))
        kp, kl, kr = self.keypoints(self.head_kp(x1)), self.keypoints(self.wl_kp(l1)), self.keypoints(self.wr_kp(r1))
        h = torch.cat([l2v, spatial, kp, wl, wr, kl, kr, s, pooled], 1)
        h = F.gelu(self.fc2(F.gelu(self.fc1(h))))
        return self.out(h).view(b, H, 14), attention


def time_ns(fn, reps, min_time=0.2):
    fn()
    samples = []
    for _ in range(reps):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += 1
            if time.perf_counter() - t0 >= min_time:
                break
        samples.append((time.perf_counter() - t0) / n * 1e9)
    samples.sort()
    return samples


def main():
    batch = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    threads = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    if threads > 0:
        torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = Policy()
    params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)
    u8 = lambda *s: torch.randint(0, 256, s, dtype=torch.uint8)
    head, left, right = u8(batch, 3, HEAD, HEAD), u8(batch, 3, WH, WW), u8(batch, 3, WH, WW)
    state, text = torch.randn(batch, 14), torch.randn(batch, T, TW)
    mask = torch.ones(batch, T, dtype=torch.bool)
    target = torch.randn(batch, H, 14)
    gaze = torch.softmax(torch.randn(batch, G * G), 1)

    def step():
        actions, attention = model(head, left, right, state, text, mask)
        tgt = gaze / gaze.sum(1, keepdim=True)
        kl = (tgt * (tgt.clamp_min(1e-12).log() - attention.clamp_min(1e-12).log())).sum(1).mean()
        loss = (actions - target).abs().mean() + 0.1 * kl
        opt.zero_grad()
        loss.backward()
        opt.step()

    def act():
        with torch.inference_mode():
            model(head[:1], left[:1], right[:1], state[:1], text[:1], mask[:1])

    for name, fn, reps, extra in (
        (f"policy_ref.train_step.b{batch}", step, 5, {"batch": batch}),
        ("policy_ref.act.b1", act, 9, {}),
    ):
        model.train(name.find("train") >= 0)
        s = time_ns(fn, reps)
        rec = {"name": name, "unit": "ns", "min": s[0], "median": s[len(s) // 2], "max": s[-1], "n": len(s),
               "params": params, "threads": torch.get_num_threads(), "torch": torch.__version__}
        rec.update(extra)
        print(json.dumps(rec))


if __name__ == "__main__":
    main()
