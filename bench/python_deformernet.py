#!/usr/bin/python3
"""The plain PyTorch DeformerNet beside ours (`tissueguard bench --compare-python`).

Times the reference-size network of tests/python/deformernet_fixture.py (Debian's
python3-torch, the same LibTorch generation and BLAS as the C++ build) on one synthetic
slab input: one member, and N members one after another, each a fresh seeded network.
No-grad inference, medians over --repeat runs after 2 warm-up runs. One JSON object on
stdout: {"threads", "members", "single_ms", "sequential_ms", "min_single_ms",
"min_sequential_ms", "torch"}.
"""
import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "python"))

import torch  # noqa: E402

from deformernet_fixture import DeformerNet, slab  # noqa: E402


def timed(fn, repeat):
    for _ in range(2):
        fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(runs), min(runs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--members", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(2022)
    nets = [DeformerNet().eval() for _ in range(a.members)]
    cur, goal = slab(1024, 4, torch.Generator().manual_seed(7))
    with torch.no_grad():
        single, single_min = timed(lambda: nets[0](cur, goal), a.repeat)
        seq, seq_min = timed(lambda: [n(cur, goal) for n in nets], a.repeat)
    print(json.dumps({"threads": torch.get_num_threads(), "members": a.members, "single_ms": single,
                      "sequential_ms": seq, "min_single_ms": single_min, "min_sequential_ms": seq_min,
                      "torch": torch.__version__}))


if __name__ == "__main__":
    main()
