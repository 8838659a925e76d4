"""The headline results of the README, docs/interpretation.md and docs/reproduction.md,
on a few of the seeds they were measured on (issue 21, item 5).

Every episode is a pure function of its scenario and seed, so these are not
samples that may fluctuate: seeds 0-7 are among the seeds 0-19 of the report
(``pfpendulum reproduce``: seed s of a cell is ``Scenario(seed=s)``), and what
the docs say of all of them must hold of each. The tolerances below are on
the figures that vary from seed to seed (times, distances), and are stated
where they are used. A failure here means a headline changed: rerun
``pfpendulum reproduce`` and ``python docs/measure_interpretation.py`` and
update the docs, or find the regression.

What a handful of seeds can detect: if a change made the pole survive with a
probability p in the cells that now hold it 20/20, the 8 seeds here all hold
with probability p^8: 17 % at p = 0.8, 6 % at 0.7 (below 0.7, 20 seeds no
longer give "holds": 14/20 has a Wilson interval reaching under 1/2). The
same holds for falls with p the probability of a fall. All episodes run the
full 20 s of the claims; those that fall end at the fall, so the duration
costs nothing there.
"""

import numpy as np

import pfpendulum as pf
from pfpendulum._laws import LAWS

SEEDS = range(8)

# The pf variant: the three named fixes of docs/interpretation.md, written out
# (the paper's law, flipped, with hinge damping 0.2 on an unbounded track).
PF_VARIANT = {
    "controller": "pf",
    "force_sign": "flipped",
    "hinge_damping": 0.2,
    "track_half_length": 1e6,
}
# The LQR baseline on the same fixed plant (hinge damping, unbounded track).
LQR = {"controller": "lqr", "hinge_damping": 0.2, "track_half_length": 1e6}
# The endless field at the paper's density: 22 pieces over the patch's 2 m.
ENDLESS = {"debris_layout": "endless", "debris_per_metre": 11.0, "debris_size": 0.005}


def run(seeds=SEEDS, **fields):
    """One 20 s world episode a seed, both cores."""
    return pf.run_episodes([pf.Scenario(seed=s, **fields) for s in seeds], threads=2)


def test_the_named_laws_are_the_packages():
    # The fields written out above are the ones the reproduction runs.
    assert LAWS["pf-variant"].fields == PF_VARIANT
    assert LAWS["lqr"].fields == LQR
    assert (pf.Scenario().debris_count, pf.Scenario().debris_size) == (22, 0.005)
    assert pf.Scenario().duration == 20.0


def test_read_literally_neither_law_balances_the_pole():
    """README; docs/reproduction.md: the eom law falls at 0.84 s without debris
    (20/20 seeds, all alike), the pf law at a median 0.53-0.54 s over 22 x 5 mm
    (20/20, CI [0.52, 0.56]). Tolerance: each fall within 0.1 s of those."""
    eom = run(controller="eom", debris_count=0)
    assert [e.end_reason for e in eom] == ["fallen"] * 8
    assert all(abs(e.fall_time - 0.84) <= 0.1 for e in eom), [e.fall_time for e in eom]
    literal_pf = run()  # Scenario()'s defaults: the pf law over the paper's 22 pieces
    assert [e.end_reason for e in literal_pf] == ["fallen"] * 8
    assert all(abs(e.fall_time - 0.54) <= 0.1 for e in literal_pf), [
        e.fall_time for e in literal_pf
    ]


def test_the_pf_variant_holds_over_the_patch_by_leaving_it():
    """docs/interpretation.md, seeds 0-9: over the paper's patch (22 x 5 mm in
    |x| < 1 m) the pf variant holds the pole 10/10 (the report: 20/20), and
    does so by leaving: the cart was last inside 1.16-1.94 s into the episode,
    spent 6-10 % of the 20 s there and ended 18.0-353.2 m away
    (docs/reproduction.md: "driving off the patch within 2 s")."""
    eps = run(**PF_VARIANT)
    assert [e.end_reason for e in eps] == ["duration"] * 8
    last_inside, fraction = [], []
    for e in eps:
        inside = (e.cart_position > -1.0) & (e.cart_position < 1.0)
        # It met the debris: the skids touched pieces while over the patch.
        assert e.debris_contacts[inside].sum() > 0
        last_inside.append(float(e.time[np.flatnonzero(inside)[-1]]))
        fraction.append(float(np.mean(inside)))
        # And it is far away at the end (10 m: about half the least of seeds 0-9).
        assert abs(e.cart_position[-1]) > 10.0
    # Tolerances: each seed leaves within 2 s ("within 2 s"; 1.94 s the latest
    # of seeds 0-9) and after 1 s, and the mean is "about 1.5 s" to within
    # 0.25 s (seeds 0-9 average 1.59 s); the time inside stays under 12 % of
    # the episode (6-10 % measured; 12 % is 2.4 s).
    assert all(1.0 <= t <= 2.0 for t in last_inside), last_inside
    assert abs(np.mean(last_inside) - 1.5) <= 0.25, last_inside
    assert max(fraction) < 0.12, fraction


def test_the_pf_variant_falls_on_every_seed_over_the_endless_field():
    """docs/reproduction.md: over the endless field (11 pieces of 5 mm a metre)
    the pf variant falls in 20 of 20 seeds, median 6.42 s (bootstrap CI
    [5.87, 6.97]), after 31 m (median). docs/interpretation.md's bench: seed 0
    falls at 6.7 s."""
    eps = run(**PF_VARIANT, **ENDLESS)
    assert [e.end_reason for e in eps] == ["fallen"] * 8
    falls = [e.fall_time for e in eps]
    for e in eps:
        # Far beyond the patch's 1 m, and still meeting debris out there: the
        # field, not the patch, is what it falls on.
        outside = np.abs(e.cart_position) > 2.0
        assert e.debris_contacts[outside].sum() > 0
    # Tolerances: each fall between 3 and 15 s (seeds 0-9: 4.76-9.80 s), and
    # the median of 8 within 1.5 s of the 20 seeds' 6.42 s: the bootstrap CI
    # of a 20-seed median is ±0.55 s, an 8-seed median's about 1.6 times wider
    # (√(20/8)), and 1.5 s is a little more than that again.
    assert all(3.0 <= t <= 15.0 for t in falls), falls
    assert abs(np.median(falls) - 6.42) <= 1.5, falls
    # The 20 seeds' median distance is 31.4 m; half of it, 15 m, leaves room.
    assert np.median([e.distance_travelled for e in eps]) > 15.0


def test_the_lqr_holds_the_pole_over_the_endless_field():
    """docs/reproduction.md: the full-state LQR on the same fixed plant holds
    the pole 20/20 over the endless field of 11 pieces of 5 mm a metre (the
    size sweep: 10/10 up to 5 mm), over debris 99 % of the time: it holds by
    riding the debris, not by leaving it. Tolerance: the pole stays within
    0.5 rad of upright (seeds 0-7 lean at most 0.27 rad)."""
    eps = run(**LQR, **ENDLESS)
    assert [e.end_reason for e in eps] == ["duration"] * 8
    for e in eps:
        assert np.max(np.abs(e.angle)) < 0.5
        assert e.debris_contacts.sum() > 100  # 2300-5500 contact-steps measured
        # It stays on the debris it shoves about (seeds 0-9 reach at most 5.0 m).
        assert np.max(np.abs(e.cart_position)) < 10.0
    # The same field and seeds bring the pf variant down (the test above).
