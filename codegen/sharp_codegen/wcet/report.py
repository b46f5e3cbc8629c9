"""report.md: the comparison across runs, the method, then one section per run.

Written for a reviewer of timing evidence: every figure says what it is
computed from, every refused pWCET says which test refused it, and the text
states what the numbers do not cover (docs/wcet.md). Deterministic: no dates,
no absolute paths, only the CSVs' names and sha256.
"""
import math
from typing import List

import numpy as np

from . import iid, runs, tail
from .analysis import METHODS, Analysis

P_HEADLINE = 1e-12


def ms(ns) -> str:
    return "–" if ns is None or not math.isfinite(ns) else f"{ns / 1e6:.3f}"


def p_fmt(p) -> str:
    return "–" if not math.isfinite(p) else (f"{p:.3g}" if p >= 1e-4 else f"{p:.1e}")


def table(head: List[str], rows: List[List[str]], right_from: int = 1) -> List[str]:
    """A markdown table; columns from `right_from` on are right-aligned (numbers)."""
    align = ["---" if i < right_from else "---:" for i in range(len(head))]
    return ["| " + " | ".join(head) + " |", "| " + " | ".join(align) + " |"] + \
           ["| " + " | ".join(r) + " |" for r in rows]


def _pwcet_cell(a: Analysis, fit, p) -> str:
    return ms(fit.pwcet[p]) if a.gives(fit) else "not given"  # a.gives(None) is False


def _iid_cell(a: Analysis) -> str:
    if not a.rejected_tests():
        return "not rejected"
    r = a.block_rung()
    return "rejected" if r is None else f"rejected; maxima of {r.b} steps not rejected"


def comparison(analyses: List[Analysis]) -> List[str]:
    rows = []
    for a in analyses:
        x = a.run.wall_ns
        rows.append([f"`{a.run.name}`", a.run.label(), str(len(x)), ms(np.median(x)), ms(np.mean(x)),
                     ms(x.max()), f"{x.max() / np.median(x):.3f}",
                     _iid_cell(a)]
                    + [_pwcet_cell(a, f, P_HEADLINE) for f in a.fits.values()])
    head = ["run", "set-up", "steps", "median (ms)", "mean (ms)", "max = WCOT (ms)", "max / median",
            "i.i.d."] + [f"pWCET {P_HEADLINE:.0e} {m} (ms)" for m in METHODS]
    return ["## Runs compared", ""] + table(head, rows, right_from=2) + [""]


def method(alpha: float) -> List[str]:
    b0, b1 = tail.MIN_BLOCK_SIZE, tail.MAX_BLOCK_SIZE
    return ["## Method", "",
            f"- Series: the wall time of every step with status `{runs.OK}`, in sample order; steps with "
            "another status are counted and left out.",
            f"- i.i.d. tests, each at alpha = {alpha}: Ljung-Box on {iid.LJUNG_BOX_LAGS} lags (at most n/5), "
            "Wald-Wolfowitz runs above/below the median (normal approximation), two-sample "
            "Kolmogorov-Smirnov of the first half against the second.",
            "- Steps not i.i.d.: the same three tests on the maxima of blocks of b steps, b = "
            f"{', '.join(str(b) for b in tail.BLOCK_LADDER)} in turn while at least {tail.MIN_BLOCKS} blocks "
            "remain, up to the first b whose maxima pass. For that b the GEV and the Gumbel are fitted to "
            "those maxima and read as a bound: a step exceeds x only if its block's maximum does, so "
            "P(step > x) <= P(block max > x) whatever the dependence inside a block, and the pWCET at p is the "
            "maxima's quantile at 1 - p. The GPD is refused (peaks over a threshold need independent steps). "
            "If no b passes, no pWCET is given for the run. The tests at each b are not corrected for the "
            "search over b: like the goodness of fit below, a pass is weak evidence.",
            f"- GEV: maximum likelihood fit of the maxima of consecutive blocks of b steps, b = n // "
            f"{tail.MIN_BLOCKS} within [{b0}, {b1}] (at least {tail.MIN_BLOCKS} blocks where n allows; "
            f"no fit below {tail.MIN_BLOCKS * b0} steps). A per-step exceedance probability p is a per-block "
            "probability P_block = 1 - (1 - p)^b (exact, not the approximation b p); the pWCET is the "
            "fitted GEV's quantile at 1 - P_block.",
            "- Gumbel: the same block maxima fitted with xi fixed at 0. With tens of blocks the estimate of xi "
            "is uncertain by about 0.1 and a negative estimate bounds the tail just above the data; where "
            "the GEV's xi is near 0 or negative, the Gumbel pWCET is the conservative figure.",
            f"- GPD: maximum likelihood fit of the excesses over the {tail.THRESHOLD_QUANTILE:.0%} quantile u "
            f"(at least {tail.MIN_EXCEEDANCES}); P(step > x) = (k / n) (1 - H(x - u)) with k exceedances, so "
            "the pWCET is u + H^-1(1 - p n / k).",
            "- Goodness of fit: one-sample Kolmogorov-Smirnov of the fitted data (block maxima, excesses) "
            "against the fitted law. Its p-value ignores that the parameters were estimated from the same "
            "data, so it rejects less often than it should: a pass is weak evidence, a rejection is strong. "
            "A rejected fit gives no pWCET.",
            "- Shape xi: < 0 bounded tail (the upper endpoint is given), 0 exponential, > 0 heavy.",
            "- Blocks: per timed block, the longest single occurrence and the largest sum of its occurrences "
            "within one step (a block that runs once per target or per worker occurs several times).", ""]


def setup(a: Analysis) -> List[str]:
    h = a.run.header
    rows = [[k, f"`{h[k]}`" if h.get(k) else "not stated"] for k in runs.HEADER_KEYS]
    rows += [[k, f"`{v}`"] for k, v in h.items() if k not in runs.HEADER_KEYS]
    rows.append(["file sha256", f"`{a.run.sha256}`"])
    return ["### Set-up", ""] + table(["field", "value"], rows, right_from=9) + [""]


def step_times(a: Analysis) -> List[str]:
    r = a.run
    rows = []
    for label, x in (("wall", r.wall_ns), ("cpu", r.cpu_ns)):
        x = x[np.isfinite(x)]
        if len(x):
            q = np.quantile(x, [0.5, 0.9, 0.99])
            rows.append([label, str(len(x)), ms(q[0]), ms(np.mean(x)), ms(np.std(x)), ms(q[1]), ms(q[2]), ms(x.max()),
                         str(int(r.sample[np.argmax(r.wall_ns)])) if label == "wall" else "–"])
    lines = ["### Step times", ""]
    lines += table(["clock", "steps", "median (ms)", "mean (ms)", "std (ms)", "p90 (ms)", "p99 (ms)",
                    "max (ms)", "max at sample"], rows)
    refused = ", ".join(f"{n} x `{s}`" for s, n in sorted(a.run.not_ok.items())) or "none"
    return lines + ["", f"Observed maximum (WCOT): **{ms(r.wall_ns.max())} ms**. Steps left out (status "
                        f"other than `{runs.OK}`): {refused}.", ""]


def blocks(a: Analysis) -> List[str]:
    if not a.blocks:
        return ["### Blocks", "", "The run has no block rows.", ""]
    rows = [[f"`{b.name}`", str(b.occurrences), ms(b.max_single), ms(b.median_step), ms(b.max_step),
             str(b.max_step_sample)] for b in a.blocks]
    head = ["block", "occurrences", "longest occurrence (ms)", "median per step (ms)", "max per step (ms)",
            "max at sample"]
    return ["### Blocks", ""] + table(head, rows) + [""]


def independence(a: Analysis) -> List[str]:
    rows = [[t.name, t.what, f"{t.statistic:.4g}", p_fmt(t.p_value), t.detail,
             "**rejected**" if t.rejects(a.alpha) else "not rejected"] for t in a.tests]
    lines = ["### Independence and identical distribution", ""]
    lines += table(["test", "null hypothesis", "statistic", "p-value", "detail", f"at alpha = {a.alpha}"],
                   rows, right_from=2)
    if not a.rejected_tests():
        return lines + ["", "No test rejects the i.i.d. hypothesis.", ""]
    r = a.block_rung()
    verdict = ("i.i.d. of the steps **rejected**; " +
               ("no block size gives i.i.d. maxima either: no pWCET is given for this run; the observed "
                "maximum is all it shows." if r is None else
                f"the maxima of blocks of {r.b} steps pass: the GEV and Gumbel pWCET are bounds from those "
                "maxima, the GPD is refused."))
    return lines + ["", verdict, ""] + block_maxima_tests(a)


def block_maxima_tests(a: Analysis) -> List[str]:
    """The block sizes tried and the p-values of their maxima's tests."""
    if not a.rungs:
        return [f"Too few steps for {tail.MIN_BLOCKS} blocks of {tail.BLOCK_LADDER[0]}: no block maxima tested.", ""]
    names = [t.name for t in a.rungs[0].tests]
    rows = [[str(r.b), str(r.blocks)] + [p_fmt(t.p_value) for t in r.tests]
            + ["not rejected" if r.passes(a.alpha) else "**rejected**"] for r in a.rungs]
    return (["Block maxima tested (p-values):", ""]
            + table(["block size b", "blocks"] + names + [f"at alpha = {a.alpha}"], rows) + [""])


def tail_fits(a: Analysis) -> List[str]:
    rows = []
    for method, fit in a.fits.items():
        if fit is None:
            rows.append([method, "too few steps", "–", "–", "–", "–", "–", "–"])
            continue
        end = fit.upper_endpoint()
        rows.append([method, fit.params, f"{fit.xi:+.3f}", ms(fit.loc), ms(fit.scale), f"{fit.gof_statistic:.3f}",
                     p_fmt(fit.gof_p), "**rejected**" if not fit.gof_p >= a.alpha else "not rejected"])
        if end is not None:
            rows[-1][1] += f"; bounded, upper endpoint {ms(end)} ms"
    head = ["fit", "data", "shape xi", "location / threshold (ms)", "scale (ms)", "KS D", "KS p", "fit"]
    return ["### Tail fit", ""] + table(head, rows, right_from=2) + [""]


def pwcet(a: Analysis) -> List[str]:
    lines = ["### pWCET", ""]
    for method in METHODS:
        why = a.refusal(method)
        lines.append(f"- {method}: {why}." if why else f"- {method}: given ({a.basis(method)}).")
    rows = [[f"{p:.0e}"] + [_pwcet_cell(a, f, p) for f in a.fits.values()] for p in tail.PROBABILITIES]
    lines += [""] + table(["exceedance probability per step"] + [f"{m} pWCET (ms)" for m in METHODS], rows)
    return lines + ["", f"Observed maximum for comparison: {ms(a.run.wall_ns.max())} ms.", ""]


def run_section(a: Analysis) -> List[str]:
    return ([f"## Run `{a.run.name}`: {a.run.label()}", ""] + setup(a) + step_times(a) + blocks(a)
            + independence(a) + tail_fits(a) + pwcet(a))


def plot_section(block_files: List[str]) -> List[str]:
    lines = ["## Plots", "", "![Step time exceedance](step_exceedance.svg)", "",
             "Per block (per-step sums, every run that has the block):", ""]
    return lines + [f"- [{f}]({f})" for f in block_files] + [""]


def render(analyses: List[Analysis], block_files: List[str], alpha: float) -> str:
    """The whole report.md text."""
    synthetic = [a.run.name for a in analyses if a.run.header.get("machine") == "synthetic"]
    lines = ["# Timing evidence report (measurement-based)", "",
             f"{len(analyses)} run(s) of `sharp_wcet`, analysed by `codegen/sharp-wcet-report` "
             "(docs/wcet.md says how to measure and what these figures do and do not cover). "
             "Times are wall-clock milliseconds per step.", ""]
    if synthetic:
        lines += [f"**SYNTHETIC DATA** (`machine: synthetic`): {', '.join(synthetic)}. "
                  "These figures describe a generator, not a machine.", ""]
    lines += comparison(analyses) + method(alpha)
    for a in analyses:
        lines += run_section(a)
    return "\n".join(lines + plot_section(block_files)).rstrip() + "\n"
