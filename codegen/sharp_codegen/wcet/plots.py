"""Exceedance plots (SVG): empirical complementary CDFs, fitted tails, pWCET points.

A log-probability axis shows what the tables cannot: where the measured tail
bends, how far the fit extrapolates beyond the last observation, and whether
runs (warm, cold, co-runner) differ in their tails or only in their medians.
Output is byte-reproducible: Agg/SVG backend, fixed `svg.hashsalt`, no date or
creator in the metadata, glyphs as paths.
"""
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.lines  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from .tail import PROBABILITIES  # noqa: E402

plt.rcParams.update({"svg.hashsalt": "sharp-wcet-report", "svg.fonttype": "path",
                     "figure.figsize": (7.0, 4.5), "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})
METADATA = {"Date": None, "Creator": None, "Format": None, "Type": None}
COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
STYLE = {"GEV": ("--", "o"), "Gumbel": ("-.", "^"), "GPD": (":", "s")}  # fitted line, pWCET marker


def ccdf(x):
    """Sorted values and P(X > x) at each, with P = (n - i) / (n + 1) so the maximum stays above 0."""
    v = np.sort(np.asarray(x, dtype=float))
    n = len(v)
    return v, (n - np.arange(n)) / (n + 1.0)


def _log_y(ax):
    """Log y axis, decade ticks only, labelled 1e-N (minor ticks and mathtext cost seconds per figure)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10.0, numticks=9))
    ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_decade))  # plain text, no mathtext parse


def _decade(y, _pos):
    return f"1e{int(round(np.log10(y)))}" if y > 0 else ""


def _save(fig, path):
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.12, top=0.92)
    fig.savefig(path, format="svg", metadata=METADATA)
    plt.close(fig)


def _tail_curve(ax, fit, colour, x_max):
    """A given fit's per-step exceedance from the bulk of its data out to its 1e-15 point."""
    top = max(fit.pwcet[PROBABILITIES[-1]], x_max)
    xs = np.linspace(fit.law.ppf(0.05) if fit.block_maxima else fit.loc, top, 200)
    ys = fit.step_exceedance(xs)
    keep = ys > 0
    line, marker = STYLE[fit.method]
    ax.plot(xs[keep] / 1e6, ys[keep], line, color=colour, lw=1.0)
    ps = sorted(fit.pwcet)
    ax.plot([fit.pwcet[p] / 1e6 for p in ps], ps, marker, mfc="none", color=colour, ms=5)


def _legend(ax, methods):
    """Runs by colour (their measured lines carry the labels), then one grey key per fit drawn."""
    keys = [matplotlib.lines.Line2D([], [], color="0.35", ls=STYLE[m][0], marker=STYLE[m][1], mfc="none",
                                    lw=1.0, ms=5, label=f"{m} fit, pWCET points") for m in STYLE if m in methods]
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + keys, fontsize=7, loc="upper right")


def step_plot(analyses, path):
    """All runs' step times: empirical CCDF, each fitted tail and its pWCET points when given."""
    fig, ax = plt.subplots()
    drawn = set()
    for i, a in enumerate(analyses):
        colour = COLOURS[i % len(COLOURS)]
        v, p = ccdf(a.run.wall_ns)
        given = [f for f in a.fits.values() if a.gives(f)]
        ax.step(v / 1e6, p, where="post", color=colour, lw=1.2,
                label=a.run.name + ("" if given else " (no pWCET)"))
        for fit in given:  # a refused fit is not drawn: a curve would read as a claim
            _tail_curve(ax, fit, colour, v[-1])
            drawn.add(fit.method)
    _log_y(ax)
    ax.set_ylim(1e-16, 1.5)
    ax.set_xlabel("step wall time (ms)")
    ax.set_ylabel("P(step time > x), per step")
    ax.set_title("Step time exceedance: measured, fitted tails, pWCET")
    _legend(ax, drawn)
    _save(fig, path)


def block_file(name: str) -> str:
    """block_<name>_exceedance.svg, the name reduced to [A-Za-z0-9_]."""
    return f"block_{re.sub(r'[^A-Za-z0-9_]', '_', name)}_exceedance.svg"


def block_plot(name, series, out_dir):
    """One block's per-step time (sum of its occurrences in a step) in every run that has it."""
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for i, (label, x) in enumerate(series):
        v, p = ccdf(x)
        ax.step(v / 1e6, p, where="post", color=COLOURS[i % len(COLOURS)], lw=1.2, label=label)
    _log_y(ax)
    ax.set_xlabel(f"{name} per step, summed over its occurrences (ms)")
    ax.set_ylabel("P(time > x), per step")
    ax.set_title(f"{name}: measured exceedance")
    ax.legend(fontsize=7, loc="lower left")
    path = os.path.join(out_dir, block_file(name))
    _save(fig, path)
    return path
