"""The paper's significance tests on per-object IoUs, all from scipy.stats.

The paper (GraphPad style) reports unpaired t-tests with the mean difference and its 95%
confidence interval, the F-test of equal variances that goes with them, a one-way ANOVA over
all methods, and Dunnett's many-to-one comparison against its own method. scipy has each of
these except the two-sample F-test, which is two lines on the F distribution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class TTest:
    t: float
    df: int
    p: float
    mean_difference: float  # mean(a) - mean(b)
    ci_low: float
    ci_high: float


@dataclass(frozen=True)
class FTest:
    f: float
    df_num: int
    df_den: int
    p: float


@dataclass(frozen=True)
class Anova:
    f: float
    df_between: int
    df_within: int
    p: float


@dataclass(frozen=True)
class DunnettRow:
    mean_difference: float  # mean(other) - mean(control)
    statistic: float
    p: float
    ci_low: float
    ci_high: float


def unpaired_t_test(a: np.ndarray, b: np.ndarray, confidence: float = 0.95) -> TTest:
    """Student's two-sample t-test (equal variances, as the paper's unpaired test)."""
    res = stats.ttest_ind(a, b, equal_var=True)
    ci = res.confidence_interval(confidence)
    return TTest(
        t=float(res.statistic),
        df=int(res.df),
        p=float(res.pvalue),
        mean_difference=float(np.mean(a) - np.mean(b)),
        ci_low=float(ci.low),
        ci_high=float(ci.high),
    )


def f_test_variances(a: np.ndarray, b: np.ndarray) -> FTest:
    """Two-sided F-test that two samples have the same variance (larger variance on top)."""
    va, vb = np.var(a, ddof=1), np.var(b, ddof=1)
    (num, dn), (den, dd) = sorted([(va, len(a) - 1), (vb, len(b) - 1)], key=lambda x: -x[0])
    f = float(num / den) if den > 0 else float("inf")
    p = float(min(1.0, 2.0 * stats.f.sf(f, dn, dd)))
    return FTest(f=f, df_num=int(dn), df_den=int(dd), p=p)


def one_way_anova(groups: list[np.ndarray]) -> Anova:
    res = stats.f_oneway(*groups)
    n = sum(len(g) for g in groups)
    return Anova(f=float(res.statistic), df_between=len(groups) - 1, df_within=n - len(groups), p=float(res.pvalue))


def dunnett_vs_control(control: np.ndarray, others: list[np.ndarray], confidence: float = 0.95) -> list[DunnettRow]:
    """Dunnett's test of each other method against the control (scipy's many-to-one)."""
    res = stats.dunnett(*others, control=control, random_state=0)
    ci = res.confidence_interval(confidence)
    return [
        DunnettRow(
            mean_difference=float(np.mean(o) - np.mean(control)),
            statistic=float(res.statistic[i]),
            p=float(res.pvalue[i]),
            ci_low=float(ci.low[i]),
            ci_high=float(ci.high[i]),
        )
        for i, o in enumerate(others)
    ]
