"""Statistics of a set of episodes: survival rates, Kaplan-Meier, bootstrap intervals.

Chosen here (docs/reproduction.md):

- survival: an episode survives when it runs its whole duration (end reason
  "duration"); any other end (fallen, off_track, non_finite, engine_panic) is
  a failure at the episode's last recorded time. Survival rates carry Wilson
  score intervals (95 %; Wilson 1927).
- time to failure: every survivor is censored at the same time (the episode's
  duration), so the Kaplan-Meier estimate (Kaplan & Meier 1958) is the
  empirical survival function; its median is the sample median of end times
  with survivors at the duration, with a percentile-bootstrap 95 % interval
  (Efron 1979; 2000 resamples, seeded). When half or more survive the median
  is censored: with more than half it exceeds the duration; with exactly half
  S(t) = 1/2 from the last failure to the duration, so every time from the
  last failure on is a median, and the sample median (the midpoint of that
  failure and the duration) is no estimate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._outcome import Outcome

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile: two-sided 95 % intervals."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927)."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got {successes}/{n}")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # The interval holds p; rounding could leave an end 1 ulp on the wrong
    # side of it (10/10 gave an upper end of 1 - 1e-16).
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def kaplan_meier(times: Sequence[float], events: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """The Kaplan-Meier survival function: step times (starting at 0) and S(t) after each."""
    t = np.asarray(times, dtype=float)
    d = np.asarray(events, dtype=bool)
    steps, surv, s = [0.0], [1.0], 1.0
    for u in np.unique(t[d]):
        at_risk = np.count_nonzero(t >= u)
        s *= 1 - np.count_nonzero((t == u) & d) / at_risk
        steps.append(float(u))
        surv.append(s)
    return np.array(steps), np.array(surv)


def median_time(times: np.ndarray) -> float:
    """Median end time, survivors at the duration (the KM median with censoring at the end)."""
    return float(np.median(times))


def bootstrap_median_interval(
    times: np.ndarray, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap 95 % interval of the median of ``times``:
    ``resamples`` resamples with replacement, drawn from ``default_rng(seed)``."""
    n = len(times)
    rng = np.random.default_rng(seed)
    boot = np.median(times[rng.integers(0, n, size=(resamples, n))], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(lo), float(hi)


def bootstrap_ratio_interval(
    numerators: np.ndarray, denominators: np.ndarray, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap 95 % interval of the pooled ratio
    ``sum(numerators) / sum(denominators)`` over units (episodes) resampled
    with replacement, ``resamples`` times from ``default_rng(seed)``; a
    resample whose denominators sum to 0 counts as a ratio of 0."""
    num = np.asarray(numerators, dtype=float)
    den = np.asarray(denominators, dtype=float)
    if num.shape != den.shape or num.ndim != 1 or num.size == 0:
        raise ValueError("numerators and denominators must be 1-D, non-empty and of one length")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, num.size, size=(resamples, num.size))
    n, d = num[idx].sum(axis=1), den[idx].sum(axis=1)
    boot = np.divide(n, d, out=np.zeros_like(n), where=d > 0)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(lo), float(hi)


def rate_tolerance(n: int, z: float = Z95) -> float:
    """What two independent survival rates of ``n`` episodes each differ by at
    the two-sided level of ``z`` in the worst case, a rate of one half:
    ``z sqrt(2 · 0.25 / n)`` (0.219 at 40, 0.127 at 120)."""
    if n <= 0:
        raise ValueError(f"n: must be positive, got {n}")
    return z * math.sqrt(0.5 / n)


def overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether the closed intervals ``a`` and ``b`` meet."""
    return a[0] <= b[1] and b[0] <= a[1]


@dataclass(frozen=True)
class Survival:
    """Survival of a set of episodes: rate with Wilson CI, median time to failure
    with CI, and the means (medians, maxima where said) of their Outcomes."""

    n: int
    survived: int
    rate: float
    rate_ci: tuple[float, float]
    duration: float
    median_end: float
    median_end_ci: tuple[float, float]
    km_time: np.ndarray
    km_survival: np.ndarray
    reasons: dict[str, int] = field(default_factory=dict)
    rms_angle: float = math.nan
    mean_estimation_error: float = math.nan
    fraction_near_debris: float = math.nan
    median_final_distance: float = math.nan
    median_distance_travelled: float = math.nan
    max_speed: float = math.nan
    """m/s: the largest cart speed of any episode."""
    contacts_per_second: float = math.nan
    error_near_zero: float = math.nan
    error_away_from_zero: float = math.nan
    force_estimate_correlation: float = math.nan
    estimate_rmse: tuple[float, float, float, float] = (math.nan,) * 4
    """The estimator's RMS error per state (p, p_dot, phi, phi_dot) over every
    row with an estimate of every episode; nan without an estimator."""

    def km_curve(self) -> tuple[np.ndarray, np.ndarray]:
        """The Kaplan-Meier steps held to the duration: (times, S(t) from each time on)."""
        return np.append(self.km_time, self.duration), np.append(
            self.km_survival, self.km_survival[-1]
        )

    @property
    def median_censored(self) -> bool:
        """True when half or more survive, so the median time to failure is not
        estimated: above the duration when more than half survive, anywhere from
        the last failure on when exactly half do (S(t) = 1/2 from there)."""
        return 2 * self.survived >= self.n

    @property
    def last_failure(self) -> float:
        """The time of the last failure (0 when none failed)."""
        return float(self.km_time[-1])


def _mean_of(outcomes: Sequence[Outcome], name: str) -> float:
    values = [getattr(o, name) for o in outcomes]
    values = [v for v in values if math.isfinite(v)]
    return float(np.mean(values)) if values else math.nan


def pooled_rmse(outcomes: Sequence[Outcome]) -> tuple[float, float, float, float]:
    """The estimator's RMS error per state over the rows of all ``outcomes``."""
    rows = np.array([o.estimate_rows for o in outcomes], dtype=float)
    if rows.sum() == 0:
        return (math.nan,) * 4
    sq = np.array(
        [np.square(o.estimate_rmse) if o.estimate_rows else np.zeros(4) for o in outcomes]
    )
    a, b, c, d = (float(v) for v in np.sqrt(rows @ sq / rows.sum()))
    return a, b, c, d


def bootstrap_mean_interval(
    values: np.ndarray, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap 95 % interval of the mean of ``values`` (the
    nan ones left out; (nan, nan) if none is left), ``resamples`` resamples
    from ``default_rng(seed)``."""
    v = _finite(values)
    if v.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(resamples, v.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def bootstrap_difference_interval(
    a: np.ndarray, b: np.ndarray, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """The percentile-bootstrap 95 % interval of mean(a) - mean(b), each
    resampled on its own (independent samples; nan values left out; (nan,
    nan) if either is left empty)."""
    x, y = _finite(a), _finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    mx = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    my = y[rng.integers(0, y.size, size=(resamples, y.size))].mean(axis=1)
    lo, hi = np.percentile(mx - my, [2.5, 97.5])
    return float(lo), float(hi)


def finite_mean(values: Sequence[float] | np.ndarray) -> float:
    """The mean of the finite ``values`` (nan if none is)."""
    v = _finite(np.asarray(values, dtype=float))
    return float(v.mean()) if v.size else math.nan


def _finite(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


def survival(outcomes: Sequence[Outcome], resamples: int = 2000, seed: int = 0) -> Survival:
    """Aggregates outcomes of one setting (same duration) into a Survival."""
    if not outcomes:
        raise ValueError("survival needs at least one outcome")
    n = len(outcomes)
    k = sum(o.survived for o in outcomes)
    times = np.array([o.duration if o.survived else o.end_time for o in outcomes])
    km_t, km_s = kaplan_meier(times, [not o.survived for o in outcomes])
    reasons: dict[str, int] = {}
    for o in outcomes:
        if not o.survived:
            reasons[o.end_reason] = reasons.get(o.end_reason, 0) + 1
    return Survival(
        n=n,
        survived=k,
        rate=k / n,
        rate_ci=wilson_interval(k, n),
        duration=max(o.duration for o in outcomes),
        median_end=median_time(times),
        median_end_ci=bootstrap_median_interval(times, resamples, seed),
        km_time=km_t,
        km_survival=km_s,
        reasons=dict(sorted(reasons.items())),
        rms_angle=_mean_of(outcomes, "rms_angle"),
        mean_estimation_error=_mean_of(outcomes, "mean_estimation_error"),
        fraction_near_debris=_mean_of(outcomes, "fraction_near_debris"),
        median_final_distance=float(np.median([o.final_distance for o in outcomes])),
        median_distance_travelled=float(np.median([o.distance_travelled for o in outcomes])),
        max_speed=float(max(o.max_speed for o in outcomes)),
        contacts_per_second=_mean_of(outcomes, "contacts_per_second"),
        error_near_zero=_mean_of(outcomes, "error_near_zero"),
        error_away_from_zero=_mean_of(outcomes, "error_away_from_zero"),
        force_estimate_correlation=_mean_of(outcomes, "force_estimate_correlation"),
        estimate_rmse=pooled_rmse(outcomes),
    )
