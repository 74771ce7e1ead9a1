"""The statistics against values worked out by hand (pooled-variance formulas, F(2, 2) tail)."""

import math

import numpy as np
import pytest
from scipy import stats

from model.evaluation.statistics import dunnett_vs_control, f_test_variances, one_way_anova, unpaired_t_test

A = np.array([1.0, 2.0, 3.0, 4.0])  # mean 2.5, variance 5/3
B = np.array([2.0, 4.0, 6.0, 8.0, 10.0])  # mean 6, variance 10
C = np.array([3.0, 3.0, 4.0])  # mean 10/3, variance 1/3


def test_unpaired_t_test_by_hand():
    pooled = (3 * 5 / 3 + 4 * 10) / 7  # 45 / 7
    se = math.sqrt(pooled * (1 / 4 + 1 / 5))
    t = unpaired_t_test(A, B)
    assert t.df == 7
    assert t.mean_difference == pytest.approx(-3.5)
    assert t.t == pytest.approx(-3.5 / se)
    half = stats.t.ppf(0.975, 7) * se
    assert (t.ci_low, t.ci_high) == (pytest.approx(-3.5 - half), pytest.approx(-3.5 + half))
    assert t.p == pytest.approx(2 * stats.t.sf(3.5 / se, 7))


def test_f_test_by_hand():
    # variances 1 and 4 with 2 and 2 degrees of freedom: F = 4, and for F(2, 2) the upper tail is 1 / (1 + F)
    f = f_test_variances(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0, 4.0]))
    assert (f.f, f.df_num, f.df_den) == (pytest.approx(4.0), 2, 2)
    assert f.p == pytest.approx(2 * 1 / (1 + 4))
    same = f_test_variances(A, A + 7)
    assert same.f == pytest.approx(1.0) and same.p == pytest.approx(1.0)


def test_anova_by_hand():
    grand = np.concatenate([A, B, C]).mean()
    ssb = sum(len(g) * (g.mean() - grand) ** 2 for g in (A, B, C))
    ssw = sum(((g - g.mean()) ** 2).sum() for g in (A, B, C))
    a = one_way_anova([A, B, C])
    assert (a.df_between, a.df_within) == (2, 9)
    assert ssb == pytest.approx(30.0) and ssw == pytest.approx(137 / 3)
    assert a.f == pytest.approx((30.0 / 2) / ((137 / 3) / 9))
    assert a.p == pytest.approx(stats.f.sf(a.f, 2, 9))


def test_dunnett_statistic_by_hand_and_adjusted_p_above_raw():
    mse = (137 / 3) / 9  # the ANOVA's within-group mean square
    rows = dunnett_vs_control(A, [B, C])
    assert rows[0].mean_difference == pytest.approx(3.5)
    assert rows[0].statistic == pytest.approx(3.5 / math.sqrt(mse * (1 / 5 + 1 / 4)))
    assert rows[1].statistic == pytest.approx((10 / 3 - 2.5) / math.sqrt(mse * (1 / 3 + 1 / 4)))
    for row in rows:
        raw = 2 * stats.t.sf(abs(row.statistic), 9)
        assert raw < row.p <= 1.0  # the many-to-one adjustment only ever raises p
        assert row.ci_low < row.mean_difference < row.ci_high
