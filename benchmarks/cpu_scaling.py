"""How much a second thread adds on this machine, for compute-bound SIMD code like the kernel's:
a numba ``prange`` loop of pure float64 arithmetic over 16 independent rows, with 1 and with
all of numba's threads, in interleaved rounds. On a machine whose cores are its own the ratio
is close to the thread count; shared or hyperthreaded virtual CPUs give less, and bound what
``parallel=True`` can gain in (b) of ``throughput.py``.

    python benchmarks/cpu_scaling.py                 # rows of 128 doubles (L1-resident)
    python benchmarks/cpu_scaling.py --width 4096    # rows that spill to L2
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def _work(x, sweeps):
    for c in prange(x.shape[0]):
        row = x[c]
        for _ in range(sweeps):
            for i in range(row.shape[0]):
                row[i] = row[i] * 0.999999 + 1e-7 * (row[i] * row[i])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--width", type=int, default=128, help="doubles per row (16 rows)")
    p.add_argument("--rounds", type=int, default=7)
    args = p.parse_args()
    x = np.ones((16, args.width))
    sweeps = max(1, 400_000_000 // (16 * args.width))
    _work(x, 1)
    threads = numba.config.NUMBA_NUM_THREADS
    times: dict[int, list[float]] = {1: [], threads: []}
    for _ in range(args.rounds):
        for n in times:
            numba.set_num_threads(n)
            t = time.perf_counter()
            _work(x, sweeps)
            times[n].append(time.perf_counter() - t)
    numba.set_num_threads(threads)
    ratios = [a / b for a, b in zip(times[1], times[threads])]
    print(f"numba threading layer {numba.threading_layer()}, {threads} threads, rows of {args.width} doubles: "
          f"1 thread {statistics.median(times[1]) * 1e3:.1f} ms, {threads} threads "
          f"{statistics.median(times[threads]) * 1e3:.1f} ms: speed-up {statistics.median(ratios):.2f}x "
          f"(rounds {min(ratios):.2f}-{max(ratios):.2f}x)")


if __name__ == "__main__":
    main()
