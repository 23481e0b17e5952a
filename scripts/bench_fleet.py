#!/usr/bin/env python3
"""Throughput of `gearscope batch --jobs 1`, `--jobs 2`, and
`gearscope.fleet.run` on a LocalCluster of 1 and of 2 worker processes (one
thread each) on the same fixed set of recordings, in one session; prints a
markdown table for docs/benchmarks.md.

    GEARSCOPE_BIN=target/release/gearscope python scripts/bench_fleet.py [--count 8] [--runs 1]

The set is scripts/bench_batch.sh's: simulator recordings at 13 m/s (seeds
5001.., every second one cracked) taken every 4th sample (10051 samples,
the evaluation grid's configuration). Each run goes into a fresh output
directory without figures; a fleet run's wall time includes starting and
closing its LocalCluster (what a caller pays; the start alone is printed
too). The load average before and after every run is printed: the machine
is shared.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def loadavg():
    return open("/proc/loadavg").read().split()[0]


def make_set(bin_, work, count):
    d = work / "set"
    d.mkdir()
    for i in range(1, count + 1):
        full = work / "full.csv"
        args = [bin_, "simulate", "--wind", "13", "--seed", str(5000 + i), "--out", str(full)]
        if i % 2 == 0:
            args.append("--crack")
        subprocess.run(args, check=True, capture_output=True)
        lines = full.read_text().splitlines()
        (d / f"r{i}.csv").write_text("\n".join([lines[0], *lines[1::4]]) + "\n")
        full.unlink()
    return d


def cli_run(bin_, data, out, jobs):
    proc = subprocess.run([bin_, "batch", str(data), "--no-figures", "--jobs", str(jobs),
                           "--out", str(out)], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"batch failed: {proc.stderr}")


def fleet_run(data, out, workers):
    # a child process per run: a fresh interpreter, as a caller's job would be
    code = ("from gearscope import fleet\n"
            "if __name__ == '__main__':\n"
            f"    r = fleet.run({str(data)!r}, {str(out)!r}, n_workers={workers}, "
            "no_figures=True, verbose=False)\n"
            "    assert r['failed'] == 0, r\n")
    script = out.parent / f"fleet-{workers}.py"
    script.write_text(code)
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"fleet failed: {proc.stderr}")


def cluster_start_seconds(workers):
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as c, Client(c):
        t1 = time.perf_counter()
    return t1 - t0, time.perf_counter() - t1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--runs", type=int, default=1)
    a = ap.parse_args()
    bin_ = os.environ.get("GEARSCOPE_BIN", "target/release/gearscope")
    version = subprocess.run([bin_, "--version"], capture_output=True, text=True).stdout.split()
    model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                  if l.startswith("model name")), "?")
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    print(f"machine: {model}, {os.cpu_count()} cores, {mem:.0f} GB; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; gearscope {version[-1]}")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        data = make_set(bin_, work, a.count)
        for w in (1, 2):
            start, stop = cluster_start_seconds(w)
            print(f"LocalCluster of {w} worker processes: started in {start:.1f} s, "
                  f"closed in {stop:.1f} s")
        print()
        print("| runner | recordings | runs | wall per run (s) | median wall (s) | "
              "recordings per minute | load average before→after each run |")
        print("|---|---|---|---|---|---|---|")
        configs = [("`gearscope batch --jobs 1`", lambda o: cli_run(bin_, data, o, 1)),
                   ("`gearscope batch --jobs 2`", lambda o: cli_run(bin_, data, o, 2)),
                   ("`fleet.run`, LocalCluster 1 worker", lambda o: fleet_run(data, o, 1)),
                   ("`fleet.run`, LocalCluster 2 workers", lambda o: fleet_run(data, o, 2))]
        for name, fn in configs:
            walls, loads = [], []
            for r in range(a.runs):
                out = work / f"out-{len(walls)}-{abs(hash(name))}"
                before = loadavg()
                t0 = time.perf_counter()
                fn(out)
                walls.append(time.perf_counter() - t0)
                loads.append(f"{before}→{loadavg()}")
                rows = json.loads((out / "batch.json").read_text())["recordings"]
                assert rows == a.count, rows
            med = statistics.median(walls)
            print(f"| {name} | {a.count} | {a.runs} | {', '.join(f'{w:.1f}' for w in walls)} | "
                  f"{med:.1f} | {60 * a.count / med:.1f} | {', '.join(loads)} |", flush=True)


if __name__ == "__main__":
    main()
