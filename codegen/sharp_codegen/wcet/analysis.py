"""One run's analysis: summary figures, i.i.d. tests, tail fits, and whether a pWCET is given.

The gate lives here, once: a pWCET is given for a fit only when the data it
fits pass every i.i.d. test and the fit's own goodness-of-fit test does not
reject. The data are the steps when they pass. When they do not (on a shared
host a preemption every second and a vCPU that is slower for minutes make
neighbouring steps alike), the GEV and Gumbel are fitted to the maxima of the
shortest block size of tail.BLOCK_LADDER whose maxima pass every test, and
their pWCET is the bound of tail.py; the GPD, which needs independent steps,
is refused. No such block size: no pWCET. The report and the plots ask
`gives` / `refusal` / `basis` and never decide on their own.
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
class BlockRung:
    """The i.i.d. tests of the maxima of blocks of b steps."""
    b: int
    blocks: int
    tests: List[iid.TestResult]

    def passes(self, alpha: float) -> bool:
        return not any(t.rejects(alpha) for t in self.tests)


@dataclass
class Analysis:
    run: runs.Run
    tests: List[iid.TestResult]
    fits: Dict[str, Optional[tail.TailFit]]  # METHODS -> fit (None: too few steps)
    blocks: List[BlockSummary] = field(default_factory=list)
    alpha: float = ALPHA
    rungs: List[BlockRung] = field(default_factory=list)  # tried when the steps are not i.i.d.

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

    def block_rung(self) -> Optional[BlockRung]:
        """The block size whose maxima the bound rests on; None for i.i.d. steps or when none passes."""
        return next((r for r in self.rungs if r.passes(self.alpha)), None)

    def refusal(self, method: str) -> Optional[str]:
        """None when the pWCET of `method` is given; otherwise why not, in words."""
        bad = self.rejected_tests()
        if bad:
            names = ", ".join(f"{t.name} p = {t.p_value:.3g}" for t in bad)
            if method == "GPD":
                return f"not given: i.i.d. rejected ({names}); peaks over a threshold need independent steps"
            if self.block_rung() is None:
                tried = ", ".join(str(r.b) for r in self.rungs) or "none (too few steps)"
                return (f"not given: i.i.d. rejected ({names}), and for the block maxima of every block "
                        f"size tried (b = {tried})")
        fit = self.fits[method]
        if fit is None:
            need = (f"{tail.MIN_EXCEEDANCES} exceedances" if method == "GPD"
                    else f"{tail.MIN_BLOCKS * tail.MIN_BLOCK_SIZE} steps")
            return f"not given: too few steps for a {method} fit (needs {need})"
        if not fit.gof_p >= self.alpha:
            return f"not given: the {method} fit is rejected by its KS test (p = {fit.gof_p:.3g})"
        return None

    def basis(self, method: str) -> str:
        """What a given pWCET of `method` rests on, in words."""
        fit = self.fits[method]
        if fit is not None and fit.bound:
            return (f"bound per step from the maxima of blocks of {fit.block} steps; they pass the i.i.d. "
                    "tests, the steps do not")
        return "per step, i.i.d. steps"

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


def block_rungs(x: np.ndarray, alpha: float) -> List[BlockRung]:
    """The ladder's block sizes with enough blocks, shortest first, up to the first that passes."""
    out = []
    for b in tail.BLOCK_LADDER:
        k = len(x) // b
        if k < tail.MIN_BLOCKS:
            break
        out.append(BlockRung(b, k, iid.all_tests(tail.block_maxima(x, b))))
        if out[-1].passes(alpha):
            break
    return out


def analyse(run: runs.Run, alpha: float = ALPHA) -> Analysis:
    """Everything the report says about one run."""
    x = run.wall_ns
    a = Analysis(run=run, tests=iid.all_tests(x), fits={}, alpha=alpha,
                 blocks=[summarise_block(run, b) for b in runs.block_names(run)])
    if a.rejected_tests():
        a.rungs = block_rungs(x, alpha)
    rung = a.block_rung()
    b = rung.b if rung else None
    a.fits = {"GEV": tail.fit_gev(x, b=b), "Gumbel": tail.fit_gev(x, xi_zero=True, b=b), "GPD": tail.fit_gpd(x)}
    return a
