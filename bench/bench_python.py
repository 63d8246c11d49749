#!/usr/bin/env python3
"""The Python module's speed (docs/python.md): update() per sample from Python, call overhead
included, and the batch call's samples/s against the C++ batch call (estimate_angles) on the same
data in the same process.

    PYTHONPATH=build/python python3 bench/bench_python.py [--minutes 10] [--repeats 7]
"""

import argparse
import statistics
import time

import numpy as np

import kneeimu
from kneeimu import _kneeimu


def best_of(repeats, fs):
    """Smallest wall time of `repeats` calls of each f in `fs` [s], the calls interleaved (the
    machine's load changes over a run). The result is freed after the clock stops, as the C++
    timing leaves its vector's destruction out."""
    best = [float("inf")] * len(fs)
    for _ in range(repeats):
        for i, f in enumerate(fs):
            t0 = time.perf_counter()
            result = f()
            best[i] = min(best[i], time.perf_counter() - t0)
            del result
    return best


def per_call_ns(calls, block=1000):
    """Median and 99th percentile over blocks of `block` calls of the per-call time [ns]."""
    per = []
    n = len(calls[0])
    for b in range(0, n - block + 1, block):
        t0 = time.perf_counter_ns()
        for k in range(b, b + block):
            calls[0][k](*calls[1][k])
        per.append((time.perf_counter_ns() - t0) / block)
    per.sort()
    return statistics.median(per), per[int(0.99 * (len(per) - 1))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the simulated walk [min]")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    cal_sim = kneeimu.simulate("calibration", duration_s=20)
    cal = kneeimu.calibrate(cal_sim.thigh, cal_sim.shank)
    walk = kneeimu.simulate("walking", duration_s=60 * args.minutes)
    seg = kneeimu.align(walk.thigh, walk.shank)[0]
    n = len(seg)
    params = kneeimu.KneeAngleParams()
    arrays = (seg.thigh_acc_m_s2, seg.thigh_gyr_rad_s, seg.shank_acc_m_s2, seg.shank_gyr_rad_s)

    est = kneeimu.KneeAngleEstimator(cal, seg.rate_hz)
    cpp_times = []
    t_angles, t_seg, t_arr, t_deg = best_of(args.repeats, [
        lambda: cpp_times.append(_kneeimu._time_cpp_batch(seg, cal, params)),
        lambda: kneeimu.angles(cal, seg),
        lambda: est.estimate(seg),
        lambda: est.estimate(*arrays, seg.flags),
        lambda: kneeimu.angles(cal, seg).knee_flexion_deg,
    ])[1:]
    cpp = min(cpp_times)

    m = min(n, 200_000)
    est.reset()
    rows = [tuple(map(tuple, x[:m])) for x in arrays]
    upd = [est.update] * m
    med_t, p99_t = per_call_ns((upd, list(zip(*rows))))
    np_rows = [list(x[:m]) for x in arrays]  # (3,) float64 arrays, one per sample
    med_a, p99_a = per_call_ns((upd, list(zip(*np_rows))))

    print(f"kneeimu Python bench: {n} samples ({args.minutes:g} min at {seg.rate_hz:g} Hz), best of {args.repeats}")
    print("| what | samples/s | vs C++ batch |")
    print("|---|---|---|")
    rate = lambda t: f"{n / t / 1e6:.2f} M"  # noqa: E731
    print(f"| C++ estimate_angles (timed in C++) | {rate(cpp)} | 1.00 |")
    for name, t in (("kneeimu.angles(cal, segment)", t_angles), ("estimator.estimate(segment)", t_seg),
                    ("estimator.estimate(4 arrays)", t_arr), ("angles(...).knee_flexion_deg", t_deg)):
        print(f"| {name} | {rate(t)} | {cpp / t:.2f} |")
    print("| update() per sample | median ns | p99 ns |")
    print(f"| update(tuple x4) | {med_t:.0f} | {p99_t:.0f} |")
    print(f"| update(ndarray (3,) x4) | {med_a:.0f} | {p99_a:.0f} |")
    assert np.isfinite(kneeimu.angles(cal, seg).fused_rad).all()


if __name__ == "__main__":
    main()
