"""Binomial intervals, exact upper bounds and the exact McNemar test, against known values."""

import numpy as np
import pytest
from scipy.stats import beta, binomtest

from timbertwin.errors import ConfigurationError
from timbertwin.experiments.stats import (
    clopper_pearson_upper,
    mcnemar_exact,
    paired_counts,
    proportion_ci,
    upper_bound_zero,
    wilson_interval,
)


def test_proportion_ci_is_scipys_wilson_interval_and_agrees_with_wilson_interval():
    ci = binomtest(93, 100).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = proportion_ci(93, 100)
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert (lo, hi) == pytest.approx((0.86250, 0.96568), abs=1e-5)
    assert (lo, hi) == pytest.approx(wilson_interval(93, 100), abs=1e-9)
    lo90, hi90 = proportion_ci(93, 100, confidence=0.90)
    assert lo < lo90 < 0.93 < hi90 < hi


def test_proportion_ci_at_the_edges_stays_in_the_unit_interval():
    lo, hi = proportion_ci(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < hi < 1.0
    lo, hi = proportion_ci(10, 10)
    assert 0.0 < lo < 1.0
    assert hi == pytest.approx(1.0, abs=1e-12)


def test_the_upper_bound_for_zero_events_in_500_trials_is_0_597_percent():
    ub = upper_bound_zero(500)
    assert ub == pytest.approx(0.0059735515, abs=1e-10)
    assert ub == pytest.approx(beta.ppf(0.95, 1, 500), rel=1e-12)
    assert ub == pytest.approx(clopper_pearson_upper(0, 500), rel=1e-12)
    assert ub == pytest.approx(3 / 500, rel=0.01)  # the rule of three
    assert upper_bound_zero(1, confidence=0.95) == pytest.approx(0.95)


def test_clopper_pearson_upper_is_the_beta_quantile_and_1_when_all_are_events():
    for k, n in ((1, 10), (3, 50), (9, 10)):
        assert clopper_pearson_upper(k, n) == pytest.approx(beta.ppf(0.95, k + 1, n - k))
    # definition: at the bound, seeing k or fewer events has probability 1 - confidence
    from scipy.stats import binom

    assert binom.cdf(3, 50, clopper_pearson_upper(3, 50)) == pytest.approx(0.05, abs=1e-9)
    assert clopper_pearson_upper(10, 10) == 1.0
    assert clopper_pearson_upper(2, 20, 0.99) > clopper_pearson_upper(2, 20, 0.95)


def test_mcnemar_exact_known_values():
    assert mcnemar_exact(0, 6) == pytest.approx(0.03125, abs=1e-15)
    assert mcnemar_exact(6, 0) == pytest.approx(0.03125, abs=1e-15)
    assert mcnemar_exact(4, 4) == 1.0
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(1, 9) == pytest.approx(22 / 1024, abs=1e-15)  # 2 (1 + 10) / 2**10
    assert mcnemar_exact(np.int64(2), np.int64(5)) == pytest.approx(binomtest(2, 7).pvalue)


def test_paired_counts_builds_the_two_by_two_table():
    a = [True, True, True, False, True, False, True, True]
    b = [True, False, False, False, True, True, False, np.bool_(False)]
    out = paired_counts(a, b)
    assert out == {
        "both": 2,
        "only_a": 4,
        "only_b": 1,
        "neither": 1,
        "p_mcnemar_exact": pytest.approx(mcnemar_exact(4, 1)),
    }
    assert paired_counts([1, 0], [0, 0])["only_a"] == 1
    assert paired_counts([], [])["p_mcnemar_exact"] == 1.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: proportion_ci(11, 10), "0 <= k <= n"),
        (lambda: proportion_ci(0, 0), "n >= 1"),
        (lambda: proportion_ci(-1, 10), "non-negative integer"),
        (lambda: proportion_ci(2.5, 10), "non-negative integer"),
        (lambda: proportion_ci(True, 10), "non-negative integer"),
        (lambda: proportion_ci(5, 10, confidence=95), "confidence must be in"),
        (lambda: proportion_ci(5, 10, confidence=float("nan")), "confidence must be in"),
        (lambda: proportion_ci(5, 10, confidence="high"), "confidence must be a number"),
        (lambda: clopper_pearson_upper(3, 2), "0 <= k <= n"),
        (lambda: clopper_pearson_upper(0, 10, confidence=1.0), "confidence must be in"),
        (lambda: upper_bound_zero(0), "n >= 1"),
        (lambda: upper_bound_zero(10, confidence=0.0), "confidence must be in"),
        (lambda: mcnemar_exact(-1, 3), "b must be a non-negative integer"),
        (lambda: mcnemar_exact(1, 0.5), "c must be a non-negative integer"),
        (lambda: paired_counts([True], [True, False]), "got 1 and 2"),
        (lambda: paired_counts([True, None], [True, False]), r"a\[1\] must be a success flag"),
        (lambda: paired_counts([True], [2]), r"b\[0\] must be a success flag"),
    ],
)
def test_bad_inputs_raise_a_configuration_error_that_says_what_is_allowed(call, message):
    with pytest.raises(ConfigurationError, match=message):
        call()
