"""Independence and identical-distribution tests of a series: the steps, or their block maxima.

Extreme-value theory turns observed maxima into exceedance probabilities only
for i.i.d. samples (or weakly dependent, stationary ones). A run whose steps
are autocorrelated (a warming cache, a thermal ramp) or drift (the first half
unlike the second) gives a tail fit that describes nothing but that run, so
no fit is given a pWCET unless the data it fits pass all of these tests
(analysis.py).
"""
from dataclasses import dataclass
from typing import List

import numpy as np
from scipy import stats

LJUNG_BOX_LAGS = 20


@dataclass
class TestResult:
    name: str
    what: str          # the null hypothesis in words
    statistic: float
    p_value: float
    detail: str        # e.g. the lag count or the run count

    def rejects(self, alpha: float) -> bool:
        return not self.p_value >= alpha  # a NaN p-value rejects: nothing was shown


def ljung_box(x: np.ndarray, lags: int = LJUNG_BOX_LAGS) -> TestResult:
    """Q = n(n+2) sum_k r_k^2 / (n-k) over lags 1..h, chi-square with h degrees of freedom.

    Implemented here: scipy has no Ljung-Box (statsmodels does; Debian's
    scipy is what the project may assume). h = min(lags, n // 5).
    """
    n = len(x)
    h = max(1, min(lags, n // 5))
    d = x - x.mean()
    denom = float(np.dot(d, d))
    if denom == 0.0:
        return TestResult("Ljung-Box", "no autocorrelation", float("nan"), float("nan"), "constant series")
    r = np.array([np.dot(d[:-k], d[k:]) / denom for k in range(1, h + 1)])
    q = n * (n + 2) * float(np.sum(r * r / (n - np.arange(1, h + 1))))
    return TestResult("Ljung-Box", "no autocorrelation", q, float(stats.chi2.sf(q, h)),
                      f"{h} lags; lag-1 autocorrelation {r[0]:+.3f}")


def runs_test(x: np.ndarray) -> TestResult:
    """Wald-Wolfowitz runs above/below the median (ties dropped), normal approximation, two-sided."""
    med = np.median(x)
    signs = x[x != med] > med
    n1, n2 = int(signs.sum()), int((~signs).sum())
    n = n1 + n2
    if n1 == 0 or n2 == 0:
        return TestResult("Runs (Wald-Wolfowitz)", "random order", float("nan"), float("nan"), "one-sided series")
    runs = 1 + int(np.count_nonzero(signs[1:] != signs[:-1]))
    mu = 2.0 * n1 * n2 / n + 1.0
    var = (mu - 1.0) * (mu - 2.0) / (n - 1.0)
    z = (runs - mu) / np.sqrt(var) if var > 0 else float("nan")
    return TestResult("Runs (Wald-Wolfowitz)", "random order", float(z), float(2.0 * stats.norm.sf(abs(z))),
                      f"{runs} runs, {mu:.1f} expected")


def halves_ks(x: np.ndarray) -> TestResult:
    """Two-sample Kolmogorov-Smirnov of the first half against the second: the same law throughout."""
    h = len(x) // 2
    res = stats.ks_2samp(x[:h], x[h:2 * h])
    return TestResult("KS first vs second half", "identical distribution", float(res.statistic),
                      float(res.pvalue), f"{h} + {h} steps")


def all_tests(x: np.ndarray) -> List[TestResult]:
    """The three tests the report runs, in the order it lists them."""
    return [ljung_box(x), runs_test(x), halves_ks(x)]
