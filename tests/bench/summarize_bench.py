#!/usr/bin/python3
"""Markdown tables from Google Benchmark JSON of sharp_bench_blocks / sharp_bench_step.

    /usr/bin/python3 tests/bench/summarize_bench.py RESULT.json [RESULT.json ...]

For every benchmark the median aggregate (or the single run) is shown:
wall ms per iteration (all B targets), ms per target (wall and CPU), the
analytic MFLOP per target and the achieved GFLOP/s (over wall and CPU time),
the mean target-set size where reported, and the build's context (ISA, load).
"""
import json
import sys

from bench_json import median_runs


def rows(doc):
    """name -> (benchmark entry, real_time_ms, cpu_time_ms): median aggregate, else the plain run."""
    return {name: (b, real_ms, cpu_ms) for name, b, real_ms, cpu_ms in median_runs(doc)}


def fmt(v, p=2):
    return "" if v is None else f"{v:.{p}f}"


def main(paths):
    for path in paths:
        with open(path) as f:
            doc = json.load(f)
        ctx = doc.get("context", {})
        print(f"### {path}\n")
        print(f"{ctx.get('isa', '')} {ctx.get('engine', '')}; host {ctx.get('host_name', '')}, "
              f"{ctx.get('num_cpus', '')} cpus, load {ctx.get('load_avg', '')}, {ctx.get('date', '')}\n")
        print("| benchmark | wall ms / iter | ms / target (wall) | ms / target (cpu) | MFLOP / target | "
              "GFLOP/s (wall) | GFLOP/s (cpu) | target set |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for name, (b, real_ms, cpu_ms) in rows(doc).items():
            c = b
            mflop = c.get("mflop_per_target")
            print(f"| {name} | {fmt(real_ms)} | {fmt(c.get('ms_per_target_wall'))} | {fmt(c.get('ms_per_target_cpu'))} "
                  f"| {fmt(mflop, 1)} | {fmt(c.get('gflops_wall'), 1)} | {fmt(c.get('gflops_cpu'), 1)} "
                  f"| {fmt(c.get('target_set'), 1)} |")
        print()


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1:])
