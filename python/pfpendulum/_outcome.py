"""One episode reduced to its measures: ``Outcome``, the one reduction.

The reproduction (pfpendulum.paper) aggregates Outcomes into survival
statistics; ``sweep(summary=True)`` writes each as a row of its table
(``_sweep.summary``). Every measure is defined once, here:

- survival: the episode ran its whole duration (end reason "duration");
- the RMS angle, sqrt(mean phi^2) over the recorded rows;
- the estimation error |phi_hat - phi| of Fig. 5 (against |phi| when the
  filter observes |phi|, eq 7's range), and its mean where |phi| is almost 0
  and elsewhere (Fig. 10's remark);
- V-D's correlation of f_hat with f1(|phi|) of eq (5);
- an estimator's error (``Scenario.estimator``): the RMS of x_hat - x per state;
- the exposure to the debris: the fraction of rows over a piece, the new
  contact pairs and their rate, the path length and the top speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._core import debris_layout, f1

NEAR_ZERO = 0.01
"""rad: "the amplitude ... is extremely small, that is, almost 0" (Fig. 10's discussion)."""

CART_FOOTPRINT = 0.2
"""m: half the cart's length on the ground (its body and skids both end 0.2 m
from its centre; rust/plant/world.rs)."""


@dataclass(frozen=True)
class Outcome:
    """The measures of one episode."""

    survived: bool
    end_time: float
    """s: the last recorded time; the failure time when not survived."""
    end_reason: str
    duration: float
    rms_angle: float
    """rad: sqrt(mean phi^2) over the recorded steps."""
    mean_estimation_error: float
    """rad: mean |phi_hat - phi| (|phi| when the filter sees |phi|); nan without a filter."""
    fraction_near_debris: float
    """Fraction of the recorded steps with a piece's starting centre under the
    cart's footprint (|x - p| < 0.2 m + half a side): how much of the run is
    spent over debris; 0 without debris."""
    final_distance: float
    """m: |p| at the end: how far from the start the cart ended."""
    distance_travelled: float = math.nan
    """m: the path length of the cart (Episode.distance_travelled)."""
    max_speed: float = math.nan
    """m/s: the largest |p_dot| (Episode.max_speed)."""
    contacts_per_second: float = math.nan
    """New cart-debris contact pairs a second: ``contacts`` over the episode's
    length (0 for an episode of no length)."""
    error_near_zero: float = math.nan
    """rad: mean |phi_hat - phi| where |phi| < NEAR_ZERO (Fig. 10's remark); nan if none."""
    error_away_from_zero: float = math.nan
    """rad: the same where |phi| >= NEAR_ZERO."""
    force_estimate_correlation: float = math.nan
    """Pearson correlation of f_hat with f1(|phi|) of eq (5): V-D's "f_hat proportional to f"."""
    fall_time: float | None = None
    """s: the time the pole passed pi/2 (Episode.fall_time); None unless it fell."""
    contacts: int = 0
    """The new cart-debris contact pairs: the rises of ``debris_contacts`` from one
    row to the next (the first row's pairs counting as new)."""
    estimate_rmse: tuple[float, float, float, float] = (math.nan,) * 4
    """m, m/s, rad, rad/s: the RMS of the estimator's error x_hat - x on [p,
    p_dot, phi, phi_dot] over the rows with an estimate; nan without an
    estimator (``Scenario.estimator`` "none")."""
    estimate_rows: int = 0
    """The rows ``estimate_rmse`` is over (to pool it over episodes)."""


def _mean_finite(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def force_target(episode) -> tuple[np.ndarray, np.ndarray]:
    """V-D's pairs (f_hat, f1(|phi|)) of eq (5), over the steps with a finite estimate.

    f_hat is finite only on control steps, whose state passed the loop's checks
    (finite, |phi| <= pi/2): the core's f1 sees no other angle.
    """
    ok = np.isfinite(episode.force_estimate) & np.isfinite(episode.angle)
    return episode.force_estimate[ok], f1(np.abs(episode.angle[ok]))


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3 or np.std(a[ok]) == 0 or np.std(b[ok]) == 0:
        return math.nan
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


def estimation_target(angle: np.ndarray, angle_input: str) -> np.ndarray:
    """What phi_hat estimates: |phi| when the filter observes |phi| (eq 7's range)."""
    return np.abs(angle) if angle_input == "abs" else angle


def estimation_error(episode) -> np.ndarray:
    """|phi_hat - phi| at each step (nan where there is no estimate; Fig. 5's y-axis)."""
    target = estimation_target(episode.angle, episode.scenario.angle_input)
    return np.abs(episode.angle_estimate - target)


def fraction_near_debris(episode) -> float:
    """The fraction of rows with a piece's starting centre within the cart's
    footprint (``CART_FOOTPRINT`` plus half a side) of the cart's position."""
    s = episode.scenario
    p = np.asarray(episode.cart_position)
    p = p[np.isfinite(p)]
    if p.size == 0 or s.plant != "world":
        return 0.0
    reach = CART_FOOTPRINT + 0.5 * s.debris_size
    lo, hi = float(p.min()) - reach, float(p.max()) + reach
    try:
        xs = debris_layout(s, lo, np.nextafter(hi, np.inf))[:, 0]
    except ValueError:
        # An interval too long to lay out (a cart that fled beyond 1e9 m, or
        # past 1e7 pieces): not measured.
        return math.nan
    if xs.size == 0:
        return 0.0
    # The nearest piece to each row's position, from the sorted centres.
    i = np.clip(np.searchsorted(xs, p), 1, xs.size - 1) if xs.size > 1 else np.zeros(p.size, int)
    nearest = np.minimum(np.abs(xs[i] - p), np.abs(xs[np.maximum(i - 1, 0)] - p))
    return float(np.mean(nearest < reach))


def contacts(episode) -> int:
    """New cart-debris contact pairs: the rises of ``debris_contacts``."""
    c = np.asarray(episode.debris_contacts, dtype=np.int64)
    if c.size == 0:
        return 0
    return int(np.sum(np.maximum(np.diff(c), 0)) + max(int(c[0]), 0))


def contacts_per_second(episode) -> float:
    """New cart-debris contact pairs a second (rises of ``debris_contacts``); 0
    for an episode of no length (one row, at t = 0)."""
    return _per_second(contacts(episode), float(episode.time[-1]))


def _per_second(count: int, end_time: float) -> float:
    return count / end_time if end_time > 0 else 0.0


def estimate_error(episode) -> tuple[tuple[float, float, float, float], int]:
    """The RMS per state of the estimator's error over the rows with an estimate,
    and their number; nan and 0 without an estimator."""
    est = getattr(episode, "state_estimate", None)
    if est is None:
        return (math.nan,) * 4, 0
    truth = np.c_[
        episode.cart_position, episode.cart_velocity, episode.angle, episode.angular_velocity
    ]
    err = np.asarray(est) - truth
    err = err[np.isfinite(err).all(axis=1)]
    if not len(err):
        return (math.nan,) * 4, 0
    a, b, c, d = (float(v) for v in np.sqrt(np.mean(err**2, axis=0)))
    return (a, b, c, d), len(err)


def outcome(episode) -> Outcome:
    """Reduces an Episode (or anything with its arrays and scenario) to an Outcome."""
    err = estimation_error(episode)
    near = np.abs(episode.angle) < NEAR_ZERO
    p = episode.cart_position
    end_time = float(episode.time[-1])
    new_contacts = contacts(episode)
    rmse, rows = estimate_error(episode)
    return Outcome(
        survived=episode.end_reason == "duration",
        end_time=end_time,
        end_reason=episode.end_reason,
        duration=float(episode.scenario.duration),
        rms_angle=float(np.sqrt(np.mean(np.square(episode.angle)))),
        mean_estimation_error=_mean_finite(err),
        fraction_near_debris=fraction_near_debris(episode),
        final_distance=float(abs(p[-1])),
        distance_travelled=float(episode.distance_travelled),
        max_speed=float(episode.max_speed),
        contacts_per_second=_per_second(new_contacts, end_time),
        error_near_zero=_mean_finite(err[near]),
        error_away_from_zero=_mean_finite(err[~near]),
        force_estimate_correlation=_correlation(*force_target(episode)),
        fall_time=getattr(episode, "fall_time", None),
        contacts=new_contacts,
        estimate_rmse=rmse,
        estimate_rows=rows,
    )
