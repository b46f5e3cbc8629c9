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


def rows(doc):
    """(name, counters, real_time_ms) per benchmark: median aggregate, else the plain run."""
    out = {}
    for b in doc.get("benchmarks", []):
        agg = b.get("aggregate_name")
        if agg not in (None, "median"):
            continue
        name = b.get("run_name", b["name"])
        for tail in ("/real_time", "/repeats:3", "/repeats:5", "/min_time:0.200", "/threads:1"):
            name = name.replace(tail, "")
        if agg is None and name in out:
            continue
        unit = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b.get("time_unit", "ns")]
        out[name] = (b, b["real_time"] * unit, b["cpu_time"] * unit)
    return out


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
