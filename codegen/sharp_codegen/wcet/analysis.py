"""One run's analysis: summary figures, i.i.d. tests, tail fits, and whether a pWCET is given.

The gate lives here, once: a pWCET is given for a fit only when no i.i.d. test
rejects and the fit's own goodness-of-fit test does not reject. The report and
the plots ask `gives` / `refusal` and never decide on their own.
"""
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from . import iid, runs, tail

ALPHA = 0.05


@dataclass
class BlockSummary:
    name: str
    occurrences: int
    max_single: float     # the longest single occurrence, ns
    median_step: float    # median over steps of the block's per-step sum, ns
    max_step: float       # the largest per-step sum, ns
    max_step_sample: int  # the sample where that was


@dataclass
class Analysis:
    run: runs.Run
    tests: List[iid.TestResult]
    gev: Optional[tail.TailFit]
    gpd: Optional[tail.TailFit]
    blocks: List[BlockSummary] = field(default_factory=list)
    alpha: float = ALPHA

    def rejected_tests(self) -> List[iid.TestResult]:
        return [t for t in self.tests if t.rejects(self.alpha)]

    def refusal(self, method: str) -> Optional[str]:
        """None when the pWCET of `method` is given; otherwise why not, in words."""
        bad = self.rejected_tests()
        if bad:
            names = ", ".join(f"{t.name} p = {t.p_value:.3g}" for t in bad)
            return f"not given: i.i.d. rejected ({names})"
        fit = self.gev if method == "GEV" else self.gpd
        if fit is None:
            need = (f"{tail.MIN_BLOCKS * tail.MIN_BLOCK_SIZE} steps" if method == "GEV"
                    else f"{tail.MIN_EXCEEDANCES} exceedances")
            return f"not given: too few steps for a {method} fit (needs {need})"
        if not fit.gof_p >= self.alpha:
            return f"not given: the {method} fit is rejected by its KS test (p = {fit.gof_p:.3g})"
        return None

    def gives(self, fit: Optional[tail.TailFit]) -> bool:
        return fit is not None and self.refusal(fit.method) is None


def summarise_block(run: runs.Run, name: str) -> BlockSummary:
    """Both per-block maxima: the longest occurrence, and the largest sum within one step."""
    occ = runs.block_occurrences(run, name)
    per_step = runs.block_per_step(run, name)
    i = int(np.argmax(per_step))
    return BlockSummary(name, len(occ), float(occ.max()) if len(occ) else float("nan"),
                        float(np.median(per_step)), float(per_step[i]), int(run.sample[i]))


def analyse(run: runs.Run, alpha: float = ALPHA) -> Analysis:
    """Everything the report says about one run."""
    x = run.wall_ns
    return Analysis(run=run, tests=iid.all_tests(x), gev=tail.fit_gev(x), gpd=tail.fit_gpd(x),
                    blocks=[summarise_block(run, b) for b in runs.block_names(run)], alpha=alpha)
