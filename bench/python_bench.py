"""Call overhead of the Python package (docs/python.md#performance): each figure side by side with
the same C++ call looped in C++ inside the same process, so both see the same machine load.

  draw_crosshair on a 224x224x3 array: gazeprompt.draw_crosshair per call from Python, the C++
      draw_crosshair looped in C++ (_core._bench_draw_crosshair), and an OpenCV-Python crosshair
      (two cv2.line, one cv2.circle on an overlay, cv2.addWeighted for the opacity: the usual way
      to draw a translucent crosshair with OpenCV);
  StreamingPredictor.step on a 224x224 frame (CPU, float32, a tiny-encoder run): the overhead is,
      per call, the Python wall time of step() and reading its result minus the C++ step's own
      time in that call (timed inside the binding); median and 90th percentile over the steps.
      The C++ step looped in C++ (StreamingPredictor._bench_step) is printed beside it;
  a long call that is not the predictor (the C++ crosshair looped ~50 ms inside one call), with
      the same overhead measure: the share of the step's overhead that any long GIL-released call
      pays on return to the interpreter.

Usage: PYTHONPATH=build/python python bench/python_bench.py [--run RUN_DIR] [--json]
Without --run, a tiny-encoder predictor is trained first with the built CLI (GP_BIN_DIR or
build/bin): `gazeprompt sim` (t1, 2 episodes) and `gazeprompt train --encoder tiny --epochs 1`.
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import gazeprompt as gp
from gazeprompt import _core


def per_call(fn, n):
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def bench_crosshair(rounds=15, n=20000):
    img = np.random.default_rng(0).integers(0, 256, (224, 224, 3), dtype=np.uint8)
    xy = (111.3, 97.8)
    py, cpp, cv = [], [], []
    import cv2

    c = (int(round(xy[0])), int(round(xy[1])))
    colour = (0, 255, 255)

    def opencv():
        overlay = img.copy()
        cv2.line(overlay, (c[0] - 12, c[1]), (c[0] + 12, c[1]), colour, 2)
        cv2.line(overlay, (c[0], c[1] - 12), (c[0], c[1] + 12), colour, 2)
        cv2.circle(overlay, c, 4, colour, 1)
        cv2.addWeighted(overlay, 0.85, img, 0.15, 0, dst=img)

    for _ in range(rounds):
        py.append(per_call(lambda: gp.draw_crosshair(img, xy), n))
        cpp.append(_core._bench_draw_crosshair(img, xy, n))
        cv.append(per_call(opencv, n // 10))
    diffs = [a - b for a, b in zip(py, cpp)]
    return {"name": "python/draw_crosshair_224", "python_us": statistics.median(py) * 1e6,
            "cpp_us": statistics.median(cpp) * 1e6, "overhead_us": statistics.median(diffs) * 1e6,
            "overhead_us_min": min(diffs) * 1e6, "overhead_us_max": max(diffs) * 1e6,
            "opencv_python_us": statistics.median(cv) * 1e6, "rounds": rounds, "calls_per_round": n}


def train_tiny(tmp):
    b = pathlib.Path(os.environ.get("GP_BIN_DIR", "build/bin")) / "gazeprompt"
    subprocess.run([str(b), "sim", "--out", str(tmp / "ds"), "--tasks", "t1", "--episodes-per-task", "2", "--quiet"],
                   check=True, capture_output=True)
    subprocess.run([str(b), "train", "--dataset", str(tmp / "ds"), "--out", str(tmp / "run"), "--encoder", "tiny",
                    "--epochs", "1", "--batch", "16", "--warmup", "1", "--lr", "1e-3"], check=True, capture_output=True)
    return tmp / "run"


def bench_step(run, steps=300):
    """Per step: the wall time of p.step(frame) plus reading gaze, confidence and timings, paired
    with the C++ step's own duration in that same call (timed inside the binding), so the step's
    variance under load cancels; also the C++ step looped in C++ (_bench_step) for reference."""
    p = gp.StreamingPredictor(run, device="cpu", bf16=False)
    p.set_instruction("stack red bowls")
    frame = np.random.default_rng(1).integers(0, 256, (224, 224, 3), dtype=np.uint8)
    for _ in range(5):
        p.step(frame)
    wall, over = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        s = p.step(frame)
        s.gaze, s.confidence, s.timings
        t1 = time.perf_counter()
        wall.append(t1 - t0)
        over.append(t1 - t0 - p._last_step_seconds)
    first, again = [], []  # reading the result right after a step (cold caches), and again
    for _ in range(30):
        s = p.step(frame)
        t0 = time.perf_counter()
        s.gaze, s.confidence, s.timings
        t1 = time.perf_counter()
        s.gaze, s.confidence, s.timings
        first.append(t1 - t0)
        again.append(time.perf_counter() - t1)
    cpp = p._bench_step(frame, 50)
    over.sort()
    return {"name": "python/streaming_step_tiny_cpu_fp32", "python_us": statistics.median(wall) * 1e6,
            "cpp_us": cpp * 1e6, "overhead_us": statistics.median(over) * 1e6,
            "overhead_us_min": over[0] * 1e6, "overhead_us_max": over[int(0.9 * len(over))] * 1e6, "steps": steps,
            "read_result_first_us": statistics.median(first) * 1e6, "read_result_again_us": statistics.median(again) * 1e6}


def bench_long_call(calls=60, n=6000):
    """The same overhead measure around a long GIL-released call that is not the predictor: the
    C++ crosshair looped n times in C++ (about as long as a tiny-run step); what remains beyond
    the C++ time is the cost of coming back to the interpreter after a long call."""
    img = np.zeros((224, 224, 3), np.uint8)
    over = []
    for _ in range(calls):
        t0 = time.perf_counter()
        per = _core._bench_draw_crosshair(img, (100.5, 100.5), n)
        over.append(time.perf_counter() - t0 - per * n)
    over.sort()
    return {"name": "python/return_after_long_cpp_call", "python_us": float("nan"), "cpp_us": per * n * 1e6,
            "overhead_us": statistics.median(over) * 1e6, "overhead_us_min": over[0] * 1e6,
            "overhead_us_max": over[int(0.9 * len(over))] * 1e6, "calls": calls}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", help="predictor run directory (default: train a tiny one)")
    ap.add_argument("--json", action="store_true", help="one JSON object per line")
    a = ap.parse_args()
    results = [bench_crosshair()]
    with tempfile.TemporaryDirectory(prefix="gp_pybench_") as tmp:
        run = pathlib.Path(a.run) if a.run else train_tiny(pathlib.Path(tmp))
        results.append(bench_step(run))
    results.append(bench_long_call())
    load = os.getloadavg()
    for r in results:
        r["loadavg_1m"] = round(load[0], 2)
        if a.json:
            print(json.dumps(r))
        else:
            extra = f", OpenCV-Python {r['opencv_python_us']:.2f} us" if "opencv_python_us" in r else ""
            if "read_result_first_us" in r:
                extra = (f"; reading gaze/confidence/timings right after a step {r['read_result_first_us']:.2f} us, "
                         f"again {r['read_result_again_us']:.2f} us")
            print(f"{r['name']}: Python {r['python_us']:.2f} us, C++ {r['cpp_us']:.2f} us, overhead "
                  f"{r['overhead_us']:.2f} us ({r['overhead_us_min']:.2f}..{r['overhead_us_max']:.2f}){extra}; "
                  f"load {load[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
