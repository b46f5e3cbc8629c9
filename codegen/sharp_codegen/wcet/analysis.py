"""One run's analysis: summary figures, i.i.d. tests, tail fits, and whether a pWCET is given.

The gate lives here, once: a pWCET is given for a fit only when no i.i.d. test
rejects and the fit's own goodness-of-fit test does not reject. The report and
the plots ask `gives` / `refusal` and never decide on their own.
"""
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from . import iid, runs, tail

ALPHA = 0.05
METHODS = ("GEV", "Gumbel", "GPD")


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
    fits: Dict[str, Optional[tail.TailFit]]  # METHODS -> fit (None: too few steps)
    blocks: List[BlockSummary] = field(default_factory=list)
    alpha: float = ALPHA

    @property
    def gev(self):
        return self.fits["GEV"]

    @property
    def gumbel(self):
        return self.fits["Gumbel"]

    @property
    def gpd(self):
        return self.fits["GPD"]

    def rejected_tests(self) -> List[iid.TestResult]:
        return [t for t in self.tests if t.rejects(self.alpha)]

    def refusal(self, method: str) -> Optional[str]:
        """None when the pWCET of `method` is given; otherwise why not, in words."""
        bad = self.rejected_tests()
        if bad:
            names = ", ".join(f"{t.name} p = {t.p_value:.3g}" for t in bad)
            return f"not given: i.i.d. rejected ({names})"
        fit = self.fits[method]
        if fit is None:
            need = (f"{tail.MIN_EXCEEDANCES} exceedances" if method == "GPD"
                    else f"{tail.MIN_BLOCKS * tail.MIN_BLOCK_SIZE} steps")
            return f"not given: too few steps for a {method} fit (needs {need})"
        if not fit.gof_p >= self.alpha:
            return f"not given: the {method} fit is rejected by its KS test (p = {fit.gof_p:.3g})"
        return None

    def any_given(self) -> bool:
        return any(self.gives(f) for f in self.fits.values())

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
    fits = {"GEV": tail.fit_gev(x), "Gumbel": tail.fit_gev(x, xi_zero=True), "GPD": tail.fit_gpd(x)}
    return Analysis(run=run, tests=iid.all_tests(x), fits=fits,
                    blocks=[summarise_block(run, b) for b in runs.block_names(run)], alpha=alpha)
