"""Reading Google Benchmark JSON, shared by compare_blocks.py and summarize_bench.py."""

# Suffixes Google Benchmark appends to a run's name; the tables name a benchmark without them.
_NAME_TAILS = ("/real_time", "/repeats:3", "/repeats:5", "/min_time:0.200", "/threads:1")
_MS_PER_UNIT = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}


def median_runs(doc):
    """(name, benchmark entry, wall ms, CPU ms) per benchmark of one JSON document, in file order.

    The median aggregate is taken where there are repetitions, else the plain
    run; a plain run whose name was already taken (another repetition) is left
    out, a median never is (it follows its repetitions).
    """
    seen = set()
    for b in doc.get("benchmarks", []):
        agg = b.get("aggregate_name")
        if agg not in (None, "median"):
            continue
        name = b.get("run_name", b["name"])
        for tail in _NAME_TAILS:
            name = name.replace(tail, "")
        if agg is None and name in seen:
            continue
        seen.add(name)
        unit = _MS_PER_UNIT[b.get("time_unit", "ns")]
        yield name, b, b["real_time"] * unit, b["cpu_time"] * unit
