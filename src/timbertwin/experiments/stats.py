"""Small statistics for campaign reports: binomial intervals and a paired test.

* :func:`wilson_interval`, :func:`proportion_ci` — two-sided Wilson score interval of a
  success rate (Wilson 1927);
* :func:`clopper_pearson_upper`, :func:`upper_bound_zero` — one-sided exact upper bound
  of a failure rate, e.g. of false accepts when none was seen (Clopper & Pearson 1934);
* :func:`mcnemar_exact`, :func:`paired_counts` — exact McNemar test of two arms run on
  the same poses (McNemar 1947; the exact, binomial form as in Fagerland, Lydersen &
  Laake 2013).

scipy is imported inside the functions (it is a dependency, but a slow import).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError


def _count(name: str, value: Any) -> int:
    """``value`` as a non-negative ``int``; bools and non-integers are refused."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, Integral):
        raise ConfigurationError(f"{name} must be a non-negative integer, got {value!r}")
    if value < 0:
        raise ConfigurationError(f"{name} must be a non-negative integer, got {value}")
    return int(value)


def _binomial_counts(k: Any, n: Any) -> tuple[int, int]:
    kk, nn = _count("k", k), _count("n", n)
    if nn < 1 or kk > nn:
        raise ConfigurationError(f"need 0 <= k <= n and n >= 1, got k={kk}, n={nn}")
    return kk, nn


def _confidence(confidence: Any) -> float:
    try:
        c = float(confidence)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"confidence must be a number in (0, 1), got {confidence!r}"
        ) from None
    if not 0.0 < c < 1.0:  # also refuses nan
        raise ConfigurationError(f"confidence must be in (0, 1), e.g. 0.95, got {confidence}")
    return c


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927).

    Args:
        successes: number of successes, ``0 <= successes <= n``.
        n: number of trials, ``n >= 1``.
        confidence: two-sided confidence level in (0, 1).

    Returns:
        ``(low, high)`` bounds of the proportion.
    """
    if n < 1 or not 0 <= successes <= n:
        raise ConfigurationError(f"need 0 <= successes <= n and n >= 1, got {successes}/{n}")
    if not 0.0 < confidence < 1.0:
        raise ConfigurationError(f"confidence must be in (0, 1), got {confidence}")
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2.0))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def proportion_ci(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided Wilson score interval of the proportion ``k / n`` (Wilson 1927).

    scipy's ``binomtest(k, n).proportion_ci(method="wilson")``; the same interval as
    :func:`wilson_interval` (Newcombe 1998, method 3, without continuity correction).

    Args:
        k: number of successes, ``0 <= k <= n``.
        n: number of trials, ``n >= 1``.
        confidence: two-sided confidence level in (0, 1).

    Returns:
        ``(low, high)`` bounds of the proportion, in [0, 1].

    Raises:
        ConfigurationError: counts not integers with ``0 <= k <= n``, ``n >= 1``, or
            ``confidence`` not in (0, 1).
    """
    kk, nn = _binomial_counts(k, n)
    c = _confidence(confidence)
    from scipy.stats import binomtest

    ci = binomtest(kk, nn).proportion_ci(confidence_level=c, method="wilson")
    return float(ci.low), float(ci.high)


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided exact upper confidence bound of a proportion (Clopper & Pearson 1934).

    The largest ``p`` with ``P(X <= k | n, p) >= 1 - confidence``, which is the
    ``confidence`` quantile of ``Beta(k + 1, n - k)``; 1.0 when ``k == n``.

    Args:
        k: number of events (e.g. false accepts), ``0 <= k <= n``.
        n: number of trials, ``n >= 1``.
        confidence: one-sided confidence level in (0, 1).

    Raises:
        ConfigurationError: as :func:`proportion_ci`.
    """
    kk, nn = _binomial_counts(k, n)
    c = _confidence(confidence)
    if kk == nn:
        return 1.0
    from scipy.stats import beta

    return float(beta.ppf(c, kk + 1, nn - kk))


def upper_bound_zero(n: int, confidence: float = 0.95) -> float:
    """One-sided exact upper bound of a rate when 0 events were seen in ``n`` trials.

    Clopper–Pearson (1934) with ``k = 0`` in closed form: ``1 - (1 - confidence)**(1/n)``
    (about ``3 / n`` at 95 %, the "rule of three", Hanley & Lippman-Hand 1983). Equal
    to :func:`clopper_pearson_upper` ``(0, n, confidence)``.

    Args:
        n: number of trials, ``n >= 1``.
        confidence: one-sided confidence level in (0, 1).

    Raises:
        ConfigurationError: ``n`` not an integer ``>= 1`` or ``confidence`` not in (0, 1).
    """
    _, nn = _binomial_counts(0, n)
    c = _confidence(confidence)
    return float(-math.expm1(math.log1p(-c) / nn))


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pair counts (McNemar 1947).

    Under the null hypothesis (both arms succeed equally often) each discordant pair is
    ``b`` or ``c`` with probability 1/2, so the p-value is the two-sided binomial test of
    ``b`` successes in ``b + c`` trials at ``p = 0.5`` (the exact conditional McNemar
    test, Fagerland, Lydersen & Laake 2013, BMC Med. Res. Methodol. 13:91). 1.0 when
    there is no discordant pair.

    Args:
        b: pairs where only the first arm succeeded, ``>= 0``.
        c: pairs where only the second arm succeeded, ``>= 0``.

    Raises:
        ConfigurationError: ``b`` or ``c`` not a non-negative integer.
    """
    bb, cc = _count("b", b), _count("c", c)
    if bb + cc == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(bb, bb + cc, 0.5).pvalue)


def _outcomes(name: str, values: Sequence[Any]) -> list[bool]:
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool | np.bool_) or (isinstance(v, Integral) and v in (0, 1)):
            out.append(bool(v))
        else:
            raise ConfigurationError(
                f"{name}[{i}] must be a success flag (True/False or 1/0), got {v!r}"
            )
    return out


def paired_counts(a: Sequence[bool], b: Sequence[bool]) -> dict[str, Any]:
    """The 2x2 table of two arms run on the same trials, and its exact McNemar p-value.

    Args:
        a: success of the first arm per trial (e.g. adaptive, by pose index).
        b: success of the second arm on the same trials, in the same order.

    Returns:
        ``{"both": n11, "only_a": b, "only_b": c, "neither": n00,
        "p_mcnemar_exact": p}`` with ``p`` from :func:`mcnemar_exact` ``(b, c)``.

    Raises:
        ConfigurationError: the sequences differ in length or hold something other
            than success flags.
    """
    xa, xb = _outcomes("a", a), _outcomes("b", b)
    if len(xa) != len(xb):
        raise ConfigurationError(
            f"paired outcomes need one of each per trial, got {len(xa)} and {len(xb)}"
        )
    both = sum(u and v for u, v in zip(xa, xb, strict=True))
    only_a = sum(u and not v for u, v in zip(xa, xb, strict=True))
    only_b = sum(v and not u for u, v in zip(xa, xb, strict=True))
    neither = len(xa) - both - only_a - only_b
    return {
        "both": both,
        "only_a": only_a,
        "only_b": only_b,
        "neither": neither,
        "p_mcnemar_exact": mcnemar_exact(only_a, only_b),
    }
