"""Runs transformers' CLIPVisionModel (random weights, openai/clip-vit-base-patch16 shape) and
`gazeprompt bench model` on the same shapes in the same run, with the same thread count, and
prints one JSON line per measurement plus a table of ratios (reference time / gazeprompt time;
> 1 means gazeprompt is faster).

    python bench/model_bench_compare.py --bin build/bin/gazeprompt --threads 2 [--big-reps 2]
"""
import argparse
import json
import statistics
import subprocess
import time

import torch
from transformers import CLIPVisionConfig, CLIPVisionModel


def time_ref(model, batch, dtype, reps):
    x = torch.randn(batch, 3, 224, 224, dtype=dtype)
    with torch.inference_mode():
        model(pixel_values=x)  # warm-up
        samples = []
        for _ in range(reps):
            t0 = time.perf_counter()
            model(pixel_values=x)
            samples.append((time.perf_counter() - t0) * 1e9)
    return statistics.median(samples)


def ours(args, name, batch):
    """One record of `gazeprompt bench model` for `name`."""
    out = subprocess.run([args.bin, "bench", "model", f"threads={args.threads}", f"big_reps={args.big_reps}",
                          "--json", "--filter", name, "--repetitions", str(args.small_reps) if batch == 1 else "0"],
                         capture_output=True, text=True, check=True).stdout
    records = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return records[0] if records else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="build/bin/gazeprompt")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--big-reps", type=int, default=2)
    ap.add_argument("--small-reps", type=int, default=7)
    ap.add_argument("--batches", default="1,64", help="comma-separated batch sizes")
    ap.add_argument("--attn", default="sdpa", help="transformers attn_implementation (sdpa or eager)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = CLIPVisionConfig(patch_size=16, attn_implementation=args.attn)
    torch.manual_seed(0)
    base = CLIPVisionModel(cfg).eval()
    rows = []
    for dtype, dt in ((torch.float32, "fp32"), (torch.bfloat16, "bf16")):
        model = base.to(dtype)
        for batch in [int(b) for b in args.batches.split(",")]:
            name = f"clip_vision_b16/cpu/{dt}/b{batch}"
            # gazeprompt first, then the reference, per measurement, to share machine conditions.
            rec = ours(args, name, batch)
            ref_ns = time_ref(model, batch, dtype, args.small_reps if batch == 1 else args.big_reps)
            ours_ns = rec["median"]
            row = dict(name=name, gazeprompt_ms=ours_ns / 1e6, transformers_ms=ref_ns / 1e6,
                       speedup_vs_ref=ref_ns / ours_ns, gflop=rec["gflop"],
                       gazeprompt_gflops=rec["gflop"] / (ours_ns * 1e-9), threads=args.threads,
                       commit=rec["commit"], attn=args.attn)
            print(json.dumps(row), flush=True)
            rows.append(row)
    by = {r["name"]: r for r in rows}
    # FastClipVision (what the streaming step and the feature cache run) against both references,
    # measured after them in the same run.
    # clip_vision_b16_fast_unpacked (at::linear instead of PackedLinear) exists only where
    # PackedLinear runs (AMX-BF16).
    for batch, variant in [(int(b), v) for b in args.batches.split(",") for v in ("fast", "fast_unpacked")]:
        name = f"clip_vision_b16_{variant}/cpu/bf16/b{batch}"
        rec = ours(args, name, batch)
        if rec is None:
            continue
        ref16, ref32 = by[f"clip_vision_b16/cpu/bf16/b{batch}"], by[f"clip_vision_b16/cpu/fp32/b{batch}"]
        row = dict(name=name, gazeprompt_ms=rec["median"] / 1e6, transformers_ms=ref16["transformers_ms"],
                   speedup_vs_ref=ref16["transformers_ms"] / (rec["median"] / 1e6),
                   speedup_vs_ref_fp32=ref32["transformers_ms"] / (rec["median"] / 1e6), gflop=rec["gflop"],
                   gazeprompt_gflops=rec["gflop"] / (rec["median"] * 1e-9),
                   frames_per_s=batch / (rec["median"] * 1e-9), threads=args.threads, commit=rec["commit"],
                   attn=args.attn)
        print(json.dumps(row), flush=True)
        rows.append(row)
    by = {r["name"]: r for r in rows}
    print("\n| measurement | gazeprompt ms | transformers ms | ref/ours | GFLOP/s |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['gazeprompt_ms']:.1f} | {r['transformers_ms']:.1f} | {r['speedup_vs_ref']:.2f} | "
              f"{r['gazeprompt_gflops']:.0f} |")
    for b in [int(b) for b in args.batches.split(",")]:
        f, h = by[f"clip_vision_b16/cpu/fp32/b{b}"], by[f"clip_vision_b16/cpu/bf16/b{b}"]
        print(f"bf16 speedup over fp32 (gazeprompt), batch {b}: {f['gazeprompt_ms'] / h['gazeprompt_ms']:.2f}x; "
              f"transformers: {f['transformers_ms'] / h['transformers_ms']:.2f}x")
        for variant in ("fast", "fast_unpacked"):
            fast = by.get(f"clip_vision_b16_{variant}/cpu/bf16/b{b}")
            if fast:
                print(f"FastClipVision bf16 ({variant}), batch {b}: {fast['frames_per_s']:.1f} frames/s, "
                      f"{fast['speedup_vs_ref']:.2f}x transformers bf16, "
                      f"{fast['speedup_vs_ref_fp32']:.2f}x transformers fp32")


if __name__ == "__main__":
    main()
