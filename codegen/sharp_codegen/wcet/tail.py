"""Extreme-value tail of the step times: GEV of block maxima, GPD of peaks over a threshold.

Several fits of one tail, because they fail differently: block maxima (GEV,
and the Gumbel: GEV with xi = 0) use every b-th extreme and need many blocks;
peaks over threshold (GPD) use every large step and depend on the threshold. Each fit is checked with a
Kolmogorov-Smirnov test of its own data against the fitted law; its pWCET is
given only when that test does not reject. Fits run on standardised data
(median 0, unit spread) so the optimiser sees numbers near 1, then are mapped
back to nanoseconds. Shape xi is the usual EVT sign: xi < 0 bounded tail
(Weibull domain), 0 exponential (Gumbel), > 0 heavy; scipy's `c` is -xi for
the GEV and +xi for the GPD.

Two readings of a block-maxima fit. Where the steps are i.i.d., a per-step
probability p is the per-block probability 1 - (1 - p)^b. Where they are not
but the maxima of long blocks are (a stationary series whose dependence dies
out within a block, analysis.py decides), the fit is read as a bound: a step
exceeds x only if its block's maximum does, so P(step > x) <= P(max > x) for
any dependence inside a block, and the pWCET at p is the maxima's quantile at
1 - p.
"""
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np
from scipy import stats

PROBABILITIES = (1e-9, 1e-12, 1e-15)
MIN_BLOCKS = 20
MIN_BLOCK_SIZE = 10
MAX_BLOCK_SIZE = 50
THRESHOLD_QUANTILE = 0.90
MIN_EXCEEDANCES = 20
# Block sizes tried, shortest first, when the steps themselves are not i.i.d.
BLOCK_LADDER = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


@dataclass
class TailFit:
    method: str              # "GEV", "Gumbel" (GEV with xi = 0) or "GPD"
    params: str              # how the data were taken (block size, threshold)
    n_fit: int               # block maxima or exceedances fitted
    xi: float
    loc: float               # GEV location; GPD threshold u (ns)
    scale: float             # ns
    gof_statistic: float
    gof_p: float
    pwcet: Dict[float, float]  # per-step exceedance probability -> ns
    law: object               # the frozen scipy distribution of the fitted data (ns)
    rate: float = 1.0         # GPD: fraction of steps above u; GEV: 1
    block: int = 1            # GEV: block size b; GPD: 1
    bound: bool = False       # GEV: read as the bound P(step > x) <= P(block max > x)

    @property
    def block_maxima(self) -> bool:
        return self.method in ("GEV", "Gumbel")

    def step_exceedance(self, x):
        """P(step > x) per step under the fit (valid in the tail it models)."""
        x = np.asarray(x, dtype=float)
        if self.bound:
            return np.clip(self.law.sf(x), 0.0, 1.0)
        if self.block_maxima:
            return -np.expm1(np.log1p(-np.clip(self.law.sf(x), 0.0, 1.0)) / self.block)
        return self.rate * self.law.sf(x - self.loc)

    def upper_endpoint(self) -> Optional[float]:
        """The fitted law's finite upper end (xi < 0), in ns; None for unbounded tails."""
        if self.xi >= 0:
            return None
        return self.loc - self.scale / self.xi  # GEV: mu - sigma/xi; GPD: u - sigma/xi


def block_size(n: int) -> Optional[int]:
    """b = n // 20 within [10, 50]: at least 20 blocks where n allows; None when n < 200."""
    b = min(MAX_BLOCK_SIZE, n // MIN_BLOCKS)
    return b if b >= MIN_BLOCK_SIZE else None


def _standardise(x):
    m, s = float(np.median(x)), float(np.std(x))
    return m, (s if s > 0 else 1.0)


def block_maxima(x: np.ndarray, b: int) -> np.ndarray:
    """The maxima of the consecutive blocks of b steps (a last partial block is left out)."""
    k = len(x) // b
    return x[:k * b].reshape(k, b).max(axis=1)


def fit_gev(x: np.ndarray, xi_zero: bool = False, b: Optional[int] = None) -> Optional[TailFit]:
    """GEV (MLE) of the maxima of consecutive blocks of b steps; None with fewer than 200 steps.

    b None: the block size of i.i.d. steps (block_size). A given b is the
    bound reading (module text); None when it leaves fewer than MIN_BLOCKS blocks.

    xi_zero fixes the shape at 0 (Gumbel): with 20-100 blocks the MLE of xi
    has a standard error near 0.1, and a slightly negative estimate bounds
    the tail just above the data; the Gumbel fit is the usual conservative
    counterpart when the data cannot tell xi from 0.
    """
    bound = b is not None
    b = block_size(len(x)) if b is None else (b if len(x) // b >= MIN_BLOCKS else None)
    if b is None:
        return None
    maxima = block_maxima(x, b)
    k = len(maxima)
    m, s = _standardise(maxima)
    z = (maxima - m) / s
    beta0 = max(np.std(z) * np.sqrt(6.0) / np.pi, 1e-3)  # Gumbel moments as the start
    start = dict(loc=np.mean(z) - 0.5772 * beta0, scale=beta0)
    c, loc, scale = stats.genextreme.fit(z, 0.0, f0=0.0, **start) if xi_zero else \
        stats.genextreme.fit(z, 0.0, **start)
    law = stats.genextreme(c, loc=m + s * loc, scale=s * scale)
    gof = stats.kstest(maxima, law.cdf)
    fit = TailFit("Gumbel" if xi_zero else "GEV", f"block size b = {b}, {k} blocks", k, -c + 0.0,
                  m + s * loc, s * scale, float(gof.statistic), float(gof.pvalue), {}, law, block=b,
                  bound=bound)
    for p in PROBABILITIES:  # P_block = p (bound) or 1 - (1 - p)^b (i.i.d. steps)
        fit.pwcet[p] = float(law.isf(p if bound else -np.expm1(b * np.log1p(-p))))
    return fit


def fit_gpd(x: np.ndarray) -> Optional[TailFit]:
    """GPD (MLE, location 0) of the excesses over the 90th percentile; None below 20 exceedances."""
    u = float(np.quantile(x, THRESHOLD_QUANTILE))
    excess = x[x > u] - u
    if len(excess) < MIN_EXCEEDANCES:
        return None
    s = float(np.mean(excess)) or 1.0
    c, _, scale = stats.genpareto.fit(excess / s, 0.0, floc=0.0, scale=1.0)
    law = stats.genpareto(c, loc=0.0, scale=s * scale)
    gof = stats.kstest(excess, law.cdf)
    rate = len(excess) / len(x)
    fit = TailFit("GPD", f"threshold u = p{THRESHOLD_QUANTILE * 100:.0f} = {u / 1e6:.3f} ms, "
                  f"{len(excess)} exceedances", len(excess), c, u, s * scale,
                  float(gof.statistic), float(gof.pvalue), {}, law, rate=rate)
    for p in PROBABILITIES:
        fit.pwcet[p] = u + float(law.isf(p / rate))  # P(X > x) = rate * P(excess > x - u)
    return fit
