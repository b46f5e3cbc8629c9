#!/usr/bin/python3
"""Before/after table of two sets of sharp_bench_blocks (or sharp_bench_step) runs.

    /usr/bin/python3 tests/bench/compare_blocks.py BEFORE.json[,BEFORE2.json...] AFTER.json[,AFTER2.json...]

Each side may be several JSON files (comma-separated): rounds of the two
builds run alternately (tests/bench/ab_blocks.sh), so that a slow phase of a
shared machine hits both. Per benchmark the median over all rounds of the
runs' median aggregates is shown, wall and CPU ms per iteration, and
after / before of the CPU time (the engine's own cost on a loaded machine).
"""
import json
import statistics
import sys

from bench_json import median_runs


def load(paths):
    """name -> ([wall ms], [cpu ms]) over the files' median aggregates (or plain runs)."""
    out = {}
    for path in paths.split(","):
        with open(path) as f:
            doc = json.load(f)
        for name, _, wall_ms, cpu_ms in median_runs(doc):
            w, c = out.setdefault(name, ([], []))
            w.append(wall_ms)
            c.append(cpu_ms)
    return out


def main(before, after):
    a, b = load(before), load(after)
    print("| benchmark | before wall | before CPU | after wall | after CPU | after/before (CPU) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in a:
        if name not in b:
            continue
        bw, bc = statistics.median(a[name][0]), statistics.median(a[name][1])
        aw, ac = statistics.median(b[name][0]), statistics.median(b[name][1])
        print(f"| {name} | {bw:.3f} | {bc:.3f} | {aw:.3f} | {ac:.3f} | {ac / bc:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
