"""What 2 threads can give on this machine: a compute-bound numba ``prange`` loop, 1 against N threads.

    python benchmarks/thread_ceiling.py [--threads 2] [--rounds 10] [--repeat 20000]

Issue 22 asks 2 threads for >= 1.85x one thread. Whether the cores can give that is a property of
the machine (a VM's vCPUs may be hyperthreads of one host core, or share it with other guests), not
of our loops, so this measures it beside them: the pair loop's arithmetic without its memory
traffic. Each thread sums, over its own half of an array that fits in L1 (4096 float64, read
``--repeat`` times), the bodies

- ``sqrt+div``: sqrt(x) / (x + 1) (the pair loop's square root and division per candidate)
- ``fma``: (x b + x) b (multiply-adds only)

with the pair loop's flags (``pysphysics.jit.PARALLEL``). The 1- and N-thread runs alternate in
one process, ``--rounds`` times; the script prints each round's ratio and the median, with the
CPU model. A loop of ours that scales like this one is at the machine's ceiling.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numba
import numpy as np
from numba import njit, prange

from pysphysics.jit import PARALLEL


@njit(**PARALLEL)
def _sum(a, nthreads, repeat, fma):
    """Each thread's half of ``a``, ``repeat`` times: sum sqrt(x)/(x + 1), or with ``fma``
    sum (x b + x) b (the branch is taken outside the loops by the compiler)."""
    n = a.size
    part = (n + nthreads - 1) // nthreads
    out = np.zeros(nthreads)
    for t in prange(nthreads):
        s = 0.0
        for r in range(repeat):
            b = 1.0 + 1e-9 * r
            for i in range(t * part, min(n, (t + 1) * part)):
                if fma:
                    x = a[i]
                    s += (x * b + x) * b
                else:
                    x = a[i] + r
                    s += np.sqrt(x) / (x + 1.0)
        out[t] = s
    return out.sum()


def _sqrt_div(a, nthreads, repeat):
    return _sum(a, nthreads, repeat, False)


def _fma(a, nthreads, repeat):
    return _sum(a, nthreads, repeat, True)


BODIES = {"sqrt+div": _sqrt_div, "fma": _fma}


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            info = dict(line.split(":", 1) for line in f if ":" in line)
        return "{} (family {}, model {})".format(*(info.get(k, "?").strip() for k in (
            "model name\t", "cpu family\t", "model\t\t")))
    except OSError:
        return platform.processor() or "unknown CPU"


def ratios(body, threads: int, rounds: int, repeat: int, n: int = 4096) -> list[float]:
    """Per round: time on 1 thread over time on ``threads`` threads (the two alternate)."""
    a = np.random.default_rng(0).random(n)
    for t in (1, threads):  # compile and warm both
        numba.set_num_threads(t)
        body(a, t, 10)
    out = []
    for _ in range(rounds):
        times = {}
        for t in (1, threads):
            numba.set_num_threads(t)
            t0 = time.perf_counter()
            body(a, t, repeat)
            times[t] = time.perf_counter() - t0
        out.append(times[1] / times[threads])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=20000)
    a = ap.parse_args(argv)
    if a.threads > numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads {a.threads}: numba has {numba.config.NUMBA_NUM_THREADS}")
    print(f"CPU: {cpu_model()}, numba {numba.__version__}")
    for name, body in BODIES.items():
        r = ratios(body, a.threads, a.rounds, a.repeat)
        print(f"{name:9s} {a.threads} threads / 1 thread, per round: "
              f"{' '.join(f'{x:.2f}' for x in r)}; median {statistics.median(r):.2f}")
    print(f"threading layer: {numba.threading_layer()}")


if __name__ == "__main__":
    main()
