#!/usr/bin/env python3
"""The GEMM probe of docs/training.md's speed section: NumPy's OpenBLAS f32 rate at the
update's hidden-layer shape, 768x256 . 256x256, on the threads OpenBLAS is given
(OPENBLAS_NUM_THREADS) and the kernels it is pinned to (OPENBLAS_CORETYPE=Haswell for
its AVX2 path, SkylakeX for AVX-512): the best of five runs of 2,000 products, printed
as one JSON line {"probe_gflops": ..., "core": ...}."""
import json
import os
import time

import numpy as np

M, K, N, PRODUCTS = 768, 256, 256, 2000
rng = np.random.default_rng(0)
a = rng.standard_normal((M, K), dtype=np.float32)
b = rng.standard_normal((K, N), dtype=np.float32)
c = np.empty((M, N), dtype=np.float32)
np.matmul(a, b, out=c)  # warm-up: threads started, pages touched
best = 0.0
for _ in range(5):
    t = time.perf_counter()
    for _ in range(PRODUCTS):
        np.matmul(a, b, out=c)
    best = max(best, 2 * M * K * N * PRODUCTS / (time.perf_counter() - t) / 1e9)
print(json.dumps({"probe_gflops": round(best, 1),
                  "core": os.environ.get("OPENBLAS_CORETYPE", "OpenBLAS's choice")}))
