#!/usr/bin/env python3
"""Timing of the Python binding (docs/PERFORMANCE.md, "Python binding").

1. wirepose.estimate on a readings CSV against the wirepose_estimate app on
   the same file (wall time of the whole app: start, layout, CSV parse, run,
   CSV write), runs interleaved, median and min of --repeats each. The
   readings are parsed once before the timing (a notebook has its arrays).
   Also CPU time: the app's user + sys (getrusage of the child) against the
   calling thread's CPU time around estimate (it runs in that thread).
2. The per-call cost of PoseEstimator.update from Python against the bare C++
   Update loop over the same rows (wirepose._wirepose._cpp_update_loop_seconds:
   the thread's CPU time around the loop inside the extension; the Python loop
   is timed with time.thread_time), interleaved, so that other processes on a
   loaded machine do not count.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py \\
        --layout=L.json --readings=R.csv --app=build/bin/wirepose_estimate \\
        [--repeats=7] [-- APP_FLAGS...]

APP_FLAGS (e.g. --check_rate=false --report_fused) go to the app and, as the
option of the same name, to Python (flags are named as the options, except
--loss_scale = loss_scale_sigmas).
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import wirepose


def read_readings(path, layout):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    col = {name: k for k, name in enumerate(header)}
    t = np.array([float(r[col["t"]]) for r in rows])
    values = np.array([[float(r[col[i]]) if r[col[i]] else np.nan for i in layout.transducer_ids]
                       for r in rows])
    return t, values


def options_from_flags(flags):
    options = {}
    for flag in flags:
        name, _, value = flag.lstrip("-").partition("=")
        if name == "loss_scale":
            name = "loss_scale_sigmas"
        options[name] = value if value else "true"  # text: the options table parses it
    return options


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--layout", required=True)
    p.add_argument("--readings", required=True)
    p.add_argument("--app", required=True)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("app_flags", nargs="*")
    a = p.parse_args()
    layout = wirepose.load_layout(a.layout)
    t, values = read_readings(a.readings, layout)
    options = options_from_flags(a.app_flags)
    n = len(t)
    print(f"{n} rows x {layout.num_transducers} transducers; options {options}")

    with tempfile.TemporaryDirectory() as tmp:
        poses = os.path.join(tmp, "poses.csv")
        app_s, py_s, app_cpu, py_cpu = [], [], [], []
        for _ in range(a.repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run([a.app, f"--layout={a.layout}", f"--readings={a.readings}",
                            f"--poses={poses}", *a.app_flags], check=True,
                           stderr=subprocess.DEVNULL)
            app_s.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            app_cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
            start, start_cpu = time.perf_counter(), time.thread_time()
            result = wirepose.estimate(layout, t, values, **options)
            py_cpu.append(time.thread_time() - start_cpu)
            py_s.append(time.perf_counter() - start)
        with open(poses) as f:
            app_status = [line.split(",")[7] for line in f.readlines()[1:]]
    assert app_status == list(result["status"]), "app and Python disagree"
    print("estimate (whole run):")
    print("  wirepose_estimate app  median %7.1f ms  min %7.1f ms" %
          (1e3 * statistics.median(app_s), 1e3 * min(app_s)))
    print("  wirepose.estimate      median %7.1f ms  min %7.1f ms  (%+.1f pct of the app)" %
          (1e3 * statistics.median(py_s), 1e3 * min(py_s),
           100 * (statistics.median(py_s) / statistics.median(app_s) - 1)))
    print("  CPU: app median %7.1f ms, estimate median %7.1f ms  (%+.1f pct of the app)" %
          (1e3 * statistics.median(app_cpu), 1e3 * statistics.median(py_cpu),
           100 * (statistics.median(py_cpu) / statistics.median(app_cpu) - 1)))

    rows = [np.ascontiguousarray(r) for r in values]
    times = [float(x) for x in t]
    cpp_s, loop_s = [], []
    for _ in range(a.repeats):
        cpp_s.append(wirepose._wirepose._cpp_update_loop_seconds(layout, t, values, **options))
        est = wirepose.PoseEstimator(layout, **options)
        update = est.update
        start = time.thread_time()
        for ti, r in zip(times, rows):
            update(ti, r)
        loop_s.append(time.thread_time() - start)
    cpp_us = 1e6 * statistics.median(cpp_s) / n
    loop_us = 1e6 * statistics.median(loop_s) / n
    print("update (per call, thread CPU time, median over runs):")
    print("  C++ PoseEstimator::Update loop  %7.2f us" % cpp_us)
    print("  Python est.update(t, row) loop  %7.2f us  (overhead %+.2f us)" %
          (loop_us, loop_us - cpp_us))
    # Minimum over runs too (the least disturbed run of each).
    print("  min over runs: C++ %.2f us, Python %.2f us (overhead %+.2f us)" %
          (1e6 * min(cpp_s) / n, 1e6 * min(loop_s) / n, 1e6 * (min(loop_s) - min(cpp_s)) / n))


if __name__ == "__main__":
    sys.exit(main())
