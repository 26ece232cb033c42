#!/usr/bin/env python3
"""Benchmarks of the `pqs` package, in one run:

1. `Filter.update` + `Filter.predict` (paper mode, three-box map) from Python against the same
   step in Python/NumPy (tests/python/numpy_pqs.py: perception of the detections, PP over the
   rule codes, the image model, the Bayes update and the prediction, on what the package
   exports). Both take the same detections (list of dicts); the beliefs are checked equal.
   Also printed: the NumPy part alone (PP + Bayes, handed perception's codes), a lower
   bound for any NumPy implementation of the step.
2. `pqs.replay(log)` against `pqs replay log` (the CLI, release build) on the same simulated
   10,000-frame log, default mode (best).

Medians of several runs. Usage (pqs installed, e.g. from the wheel; from the repo root):
    python benches/python_filter.py [--pqs target/release/pqs] [--runs 5]
"""

import argparse
import math
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import pqs

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
from numpy_pqs import NumpyFilter, NumpyPQS  # noqa: E402

MAP = ROOT / "maps" / "three_boxes.toml"


def frames(m, n):
    """Detections along a loop about the landmarks (camera facing inwards)."""
    out = []
    for a in np.linspace(0.0, 6.0 * math.pi, n, endpoint=False):
        r = 3.6 + 0.6 * math.sin(0.37 * a)
        x, y = 1.5 + r * math.cos(a), 1.2 + r * math.sin(a)
        out.append(m.view(x, y, a + math.pi / 2))
    return out


def per_step(fns, steps, runs, block=0.2):
    """Per function, the median over `runs` of the time of one step, s. The functions take
    turns within each run, and each is repeated to fill about `block` seconds, so a busy
    machine slows them alike."""
    repeats = []
    for fn in fns:
        t0 = time.perf_counter()
        fn()
        repeats.append(max(1, round(block / (time.perf_counter() - t0))))
    times = [[] for _ in fns]
    for _ in range(runs):
        for fn, k, t in zip(fns, repeats, times):
            t0 = time.perf_counter()
            for _ in range(k):
                fn()
            t.append((time.perf_counter() - t0) / (k * steps))
    return [statistics.median(t) for t in times]


def bench_filter(runs, n=2000):
    m = pqs.Map.load(MAP)
    dets = frames(m, n)
    seer = pqs.Filter(m)
    codes = [seer.perceive(d) for d in dets]
    seen = sum(1 for c in codes if (c != -2).any())

    f = pqs.Filter(m)

    def rust():
        f.reset()
        for d in dets:
            f.update(d)
            f.predict()

    template = pqs.Filter(m)
    mats = (template.transition_matrix(), template.image_model(), template.rule_codes())

    def numpy_full():
        ref = NumpyFilter(m, template)
        for d in dets:
            ref.update(d)
            ref.predict()
        numpy_full.belief = ref.belief

    def numpy_given_codes():
        ref = NumpyPQS(*mats)
        for c in codes:
            ref.update(c)
            ref.predict()
        numpy_given_codes.belief = ref.belief

    t_rust, t_full, t_codes = per_step([rust, numpy_full, numpy_given_codes], n, runs)
    diff = max(
        float(np.abs(f.belief - numpy_full.belief).max()),
        float(np.abs(f.belief - numpy_given_codes.belief).max()),
    )
    assert diff < 1e-9, f"beliefs differ by {diff}"
    print(f"filter/three-boxes: {n} frames ({seen} with a pair seen), {runs} runs, interleaved, medians")
    print(f"  pqs.Filter update+predict:                  {t_rust * 1e6:8.2f} µs/step")
    print(f"  Python/NumPy update+predict (same step):    {t_full * 1e6:8.2f} µs/step"
          f"   ratio {t_full / t_rust:.1f}x")
    print(f"  NumPy PP+Bayes only (handed the codes):     {t_codes * 1e6:8.2f} µs/step"
          f"   ratio {t_codes / t_rust:.1f}x")
    print(f"  beliefs equal to {diff:.1e}")


def bench_replay(exe, runs, log):
    if not log.exists():
        subprocess.run(
            [exe, "simulate", str(MAP), "-o", str(log), "--duration", "334"],
            check=True, stdout=subprocess.DEVNULL,
        )
    cli, py = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([exe, "replay", str(log)], check=True, stdout=subprocess.DEVNULL)
        cli.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = pqs.replay(log)
        py.append(time.perf_counter() - t0)
    c, p = statistics.median(cli), statistics.median(py)
    print(f"replay/three-boxes: {len(r)} frames, mode best, {runs} runs each, interleaved, medians")
    print(f"  pqs replay (CLI): {c:.3f} s    pqs.replay: {p:.3f} s    ratio py/CLI: {p / c:.3f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pqs", default=str(ROOT / "target" / "release" / "pqs"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--log", default=os.path.join(tempfile.gettempdir(), "pqs-bench-334s.mcap"))
    args = ap.parse_args()
    bench_filter(args.runs)
    bench_replay(args.pqs, args.runs, pathlib.Path(args.log))


if __name__ == "__main__":
    main()
