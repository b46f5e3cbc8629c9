"""codegen/sharp-wcet-report: read the CSVs, analyse each, write report.md and the plots.

Exit status: 0 on success, 2 when an input cannot be read or is not a
sharp_wcet CSV (nothing is written then: a report of part of the runs would
compare what it was not asked to), 1 when the output cannot be written.
"""
import argparse
import os
import sys

from . import runs

EXIT_INPUT = 2


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="sharp-wcet-report", description=(
        "Timing evidence from sharp_wcet CSVs: per run the step and block figures, i.i.d. tests, "
        "GEV / Gumbel / GPD tail fits and pWCET at 1e-9, 1e-12, 1e-15 per step; a comparison across runs; "
        "exceedance plots (docs/wcet.md)."))
    ap.add_argument("csv", nargs="+", help="sharp_wcet CSV files, one per run (warm, cold, co-runner, ...)")
    ap.add_argument("--out", required=True, help="directory for report.md and the SVG plots (created)")
    ap.add_argument("--alpha", type=float, default=0.05, help="significance level of every test (default 0.05)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    if not 0 < a.alpha < 1:
        ap.error("--alpha must be in (0, 1)")
    return a


def read_all(paths):
    """Every run, or (None, message) for the first that cannot be read."""
    out = []
    for p in paths:
        try:
            out.append(runs.read_run(p))
        except OSError as e:
            return None, f"{p}: {e.strerror or e}"
        except runs.RunFormatError as e:
            return None, f"{p}: not a sharp_wcet CSV: {e}"
    names = [r.name for r in out]
    for i, r in enumerate(out):  # two files of one name (other folders) keep apart in tables and legends
        if names.count(r.name) > 1:
            r.path = os.path.join(os.path.dirname(r.path), f"{r.name}#{i + 1}.csv")
    return out, None


def write_outputs(analyses, out_dir, alpha):
    """The plots first (the report links them), then report.md; the list of files written."""
    from . import plots, report  # matplotlib only once the inputs are known to be good
    os.makedirs(out_dir, exist_ok=True)
    written = [os.path.join(out_dir, "step_exceedance.svg")]
    plots.step_plot(analyses, written[0])
    names = []
    for a in analyses:
        names += [b.name for b in a.blocks if b.name not in names]
    block_files = []
    for name in names:
        series = [(a.run.name, runs.block_per_step(a.run, name)) for a in analyses if name in a.run.blocks]
        written.append(plots.block_plot(name, series, out_dir))
        block_files.append(os.path.basename(written[-1]))
    path = os.path.join(out_dir, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write(report.render(analyses, block_files, alpha))
    return [path] + written


def main(argv=None) -> int:
    a = parse_args(sys.argv[1:] if argv is None else argv)
    loaded, error = read_all(a.csv)
    if error:
        print(f"sharp-wcet-report: error: {error}", file=sys.stderr)
        return EXIT_INPUT
    from .analysis import analyse
    analyses = [analyse(r, a.alpha) for r in loaded]
    try:
        written = write_outputs(analyses, a.out, a.alpha)
    except OSError as e:
        print(f"sharp-wcet-report: error: {e.filename or a.out}: {e.strerror or e}", file=sys.stderr)
        return 1
    if not a.quiet:
        for an in analyses:
            given = "pWCET given" if an.any_given() else "no pWCET"
            print(f"sharp-wcet-report: {an.run.name}: {len(an.run.wall_ns)} steps, max "
                  f"{an.run.wall_ns.max() / 1e6:.3f} ms, {given}")
        print(f"sharp-wcet-report: wrote {len(written)} files to {a.out}")
    return 0
