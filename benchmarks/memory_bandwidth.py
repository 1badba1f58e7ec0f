"""The machine's memory bandwidth with one and with two processes: the ceiling of a 2-rank speedup
for memory-bound work (sparse assembly, 2D factorisations, triangular solves).

Each process runs the STREAM triad a = b + s c on float64 arrays of N elements (3 x 8 N bytes
moved per pass; N = 2e7, 480 MB, far beyond the caches), REPEATS passes, and reports its
bandwidth over all passes; with two processes both run at once (started together, each
timed over its passes). The
ratio of the summed bandwidth of two processes to that of one is the speedup two ranks can
reach where the work is bound by memory traffic, whatever the code.

    python -m benchmarks.memory_bandwidth
"""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np

N, REPEATS = 20_000_000, 10


def triad(barrier, out) -> None:
    b, c = np.ones(N), np.full(N, 2.0)
    a = np.empty(N)
    np.add(b, 3.0 * c, out=a)  # warm up: pages touched
    barrier.wait()
    t = time.perf_counter()
    for _ in range(REPEATS):  # timed as a whole: the two processes overlap throughout
        np.multiply(c, 3.0, out=a)
        np.add(a, b, out=a)  # a = b + 3 c: two passes over a, one over b and c
    out.put(REPEATS * 5 * 8 * N / (time.perf_counter() - t) / 1e9)  # GB/s: reads c, b, a; writes a twice


def bandwidth(processes: int) -> list[float]:
    barrier, out = mp.Barrier(processes), mp.Queue()
    ps = [mp.Process(target=triad, args=(barrier, out)) for _ in range(processes)]
    for p in ps:
        p.start()
    rates = [out.get() for _ in ps]
    for p in ps:
        p.join()
    return rates


def main() -> None:
    one = bandwidth(1)[0]
    two = bandwidth(2)
    print(f"one process: {one:.1f} GB/s")
    print(f"two processes at once: {two[0]:.1f} + {two[1]:.1f} = {sum(two):.1f} GB/s")
    print(f"ceiling of a 2-rank speedup for memory-bound work: {sum(two) / one:.2f}")


if __name__ == "__main__":
    main()
