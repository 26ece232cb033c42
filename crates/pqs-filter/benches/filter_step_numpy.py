#!/usr/bin/env python3
"""Time the PQS filter step in NumPy on the matrices the Rust benchmark exported.

One step = prediction (b' = T^T b) + update (b'' = l * b', normalised): the same work as the
Rust `filter/step/<graph>/<n>` benchmark. Dense: a full N x N matrix product. Sparse: the
COO entries through np.bincount (no SciPy needed). Prints medians in microseconds and, when
criterion's estimates are found, the ratio NumPy / Rust. `--only NAME` times one graph.
"""
import json
import pathlib
import statistics
import sys
import time

import numpy as np

root = pathlib.Path(__file__).resolve().parents[3]
data = json.loads((root / "target/pqs-bench/filter_step.json").read_text())
criterion = root / "target/criterion/filter"


def median_us(step, b, repeats=7, min_time=0.2):
    # Calibrate the loop count to about min_time per repeat, then take the median.
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            b = step(b)
        if time.perf_counter() - t0 > min_time / 4 or n > 1 << 20:
            break
        n *= 2
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            b = step(b)
        samples.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(samples)


def rust_us(name, n):
    est = criterion / f"step_{name}" / str(n) / "new/estimates.json"
    if not est.exists():
        return None
    return json.loads(est.read_text())["median"]["point_estimate"] / 1e3


only = sys.argv[sys.argv.index("--only") + 1] if "--only" in sys.argv else None
for name, g in data.items():
    if only and name != only:
        continue
    n = g["n"]
    rows, cols, vals = (np.asarray(g[k]) for k in ("rows", "cols", "vals"))
    lik = np.asarray(g["likelihood"])
    b0 = np.full(n, 1.0 / n)

    def sparse(b):
        b = np.bincount(cols, weights=vals * b[rows], minlength=n)
        b *= lik
        return b / b.sum()

    results = {"sparse": median_us(sparse, b0)}
    if n <= 20000:
        dense_t = np.zeros((n, n))
        np.add.at(dense_t, (rows, cols), vals)
        dense_tt = np.ascontiguousarray(dense_t.T)

        def dense(b):
            b = dense_tt @ b
            b *= lik
            return b / b.sum()

        # Both versions compute the same step.
        assert np.allclose(dense(b0), sparse(b0))
        results["dense"] = median_us(dense, b0, repeats=5 if n > 1000 else 7)
    rust = rust_us(name, n)
    for kind, us in results.items():
        ratio = f", {us / rust:.1f}x the Rust step ({rust:.2f} us)" if rust else ""
        print(f"numpy-{kind}/step/{name}/{n}: median {us:.2f} us{ratio}")
sys.stdout.flush()
