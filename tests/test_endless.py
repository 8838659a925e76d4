"""The endless debris field and the world presets, from Python."""

import itertools
import math

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf

ENDLESS = pf.Scenario(debris_layout="endless", debris_per_metre=11.0, seed=5)


def test_layout_is_an_n_by_2_float_array_of_resting_centres():
    xy = pf.debris_layout(ENDLESS, -10.0, 10.0)
    assert xy.dtype == np.float64 and xy.ndim == 2 and xy.shape[1] == 2
    # About 220 pieces over 20 m (Poisson: 4.5 standard deviations).
    assert abs(len(xy) - 220) < 4.5 * math.sqrt(220)
    assert np.all(np.diff(xy[:, 0]) >= 1.5 * ENDLESS.debris_size * (1 - 1e-12))
    assert np.all(xy[:, 1] == ENDLESS.debris_size / 2)
    assert np.all((xy[:, 0] >= -10) & (xy[:, 0] < 10))


# No branch: every passing example compares the pieces; the floor is nine
# tenths of the 40.
@reaches(same=36)
@settings(max_examples=40, deadline=None)
@given(
    cuts=st.lists(st.floats(-200, 200, allow_nan=False), min_size=1, max_size=5),
    seed=st.integers(0, 2**64 - 1),
)
def test_split_intervals_give_the_same_pieces(cuts, seed):
    s = ENDLESS.replace(seed=seed)
    edges = sorted({-200.0, 200.0, *cuts})
    whole = pf.debris_layout(s, edges[0], edges[-1])
    parts = [pf.debris_layout(s, a, b) for a, b in itertools.pairwise(edges)]
    assert np.array_equal(whole, np.concatenate(parts))
    reached("same")


def test_the_patch_is_laid_out_too_and_the_analytic_plant_has_none():
    patch = pf.Scenario(seed=3)
    xy = pf.debris_layout(patch, -math.inf, math.inf)
    assert len(xy) == patch.debris_count
    assert np.all((xy[:, 0] > -1) & (xy[:, 0] < 1))
    left = pf.debris_layout(patch, -math.inf, 0.0)
    right = pf.debris_layout(patch, 0.0, math.inf)
    assert np.array_equal(np.concatenate([left, right]), xy)
    assert pf.debris_layout(patch.replace(plant="analytic"), -5, 5).shape == (0, 2)


def test_the_layout_is_the_world_the_episode_starts_with():
    s = ENDLESS.replace(duration=0.02, pose_every=1, controller="none")
    e = pf.run_episode(s)
    drawn = e.poses[0, 2:, 0]
    assert len(drawn) == round(4 * s.debris_per_metre)
    xy = pf.debris_layout(s, drawn.min(), np.nextafter(drawn.max(), np.inf))
    np.testing.assert_allclose(xy[:, 0], drawn, atol=1e-9)


@pytest.mark.parametrize(
    ("changes", "lo", "hi", "name"),
    [
        ({}, 1.0, 0.0, "x_min"),
        ({}, math.nan, 0.0, "x_min"),
        ({}, 0.0, math.nan, "x_max"),
        ({}, 0.0, math.inf, "x_max"),
        ({}, 0.0, 1e8, "x_max"),
        ({"debris_per_metre": -1.0}, 0.0, 1.0, "debris_per_metre"),
        ({"debris_per_metre": math.nan}, 0.0, 1.0, "debris_per_metre"),
        ({"debris_per_metre": 70.0}, 0.0, 1.0, "debris_per_metre"),
        ({"debris_per_metre": 20.0, "debris_size": 0.02}, 0.0, 1.0, "debris_per_metre"),
    ],
)
def test_bad_values_are_refused_by_name(changes, lo, hi, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        pf.debris_layout(ENDLESS.replace(**changes), lo, hi)


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"debris_layout": "carpet"}, "debris_layout"),
        ({"world_preset": "physx4"}, "world_preset"),
        ({"debris_per_metre": math.nan}, "debris_per_metre"),
        ({"debris_per_metre": -0.5}, "debris_per_metre"),
        ({"debris_per_metre": 67.0}, "debris_per_metre"),
    ],
)
def test_bad_scenarios_are_refused_by_name(changes, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        pf.Scenario(**{"debris_layout": "endless", **changes})


def test_wrong_types_are_type_errors():
    with pytest.raises(TypeError, match=r"^scenario"):
        pf.debris_layout("endless", 0.0, 1.0)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^x_min"):
        pf.debris_layout(ENDLESS, "0", 1.0)  # type: ignore[arg-type]


def test_the_patch_density_rule_does_not_bind_the_endless_field():
    # 22 pieces of 5 cm do not fit the 2 m patch, but an endless field of them
    # at 5 a metre does: each layout's own rule applies.
    with pytest.raises(ValueError, match=r"^debris_count"):
        pf.Scenario(debris_size=0.05)
    pf.Scenario(debris_size=0.05, debris_layout="endless", debris_per_metre=5.0)


def test_episodes_record_distance_and_top_speed():
    e = pf.run_episode(ENDLESS.replace(duration=2.0, force_sign="flipped", hinge_damping=0.2))
    p, v = e.cart_position, e.cart_velocity
    assert e.distance_travelled == pytest.approx(np.sum(np.abs(np.diff(p))), rel=1e-12)
    assert e.max_speed == np.max(np.abs(v))
    assert e.distance_travelled >= abs(p[-1] - p[0])


def test_endless_episodes_are_deterministic_and_pickle():
    import pickle

    s = ENDLESS.replace(
        duration=3.0, force_sign="flipped", hinge_damping=0.2, world_preset="physx2"
    )
    a, b = pf.run_episode(s), pf.run_episode(s)
    assert a == b
    assert pickle.loads(pickle.dumps(a)) == a
    assert a.distance_travelled == b.distance_travelled


def test_presets_resolve_the_unset_fields_and_change_the_run():
    s = pf.Scenario(duration=3.0, debris_layout="endless", seed=2)
    runs = {p: pf.run_episode(s.replace(world_preset=p)) for p in pf.WORLD_PRESETS}
    assert pf.WORLD_PRESETS == ["rapier", "physx2", "physx3"]
    assert s.solver_iterations is None and s.ground_friction is None
    assert runs["rapier"] != runs["physx2"] and runs["physx2"] != runs["physx3"]
    # Setting the preset's own values explicitly gives the same run.
    explicit = pf.run_episode(
        s.replace(
            world_preset="physx2", solver_iterations=4, ground_friction=0.5, debris_friction=0.5
        )
    )
    assert np.array_equal(explicit.angle, runs["physx2"].angle)
    assert np.array_equal(explicit.cart_position, runs["physx2"].cart_position)


LAYOUT = ["debris_per_metre", "debris_size", "debris_count", "x_min", "x_max"]


@st.composite
def layouts(draw):
    """A valid layout (a density up to the densest that fits the size, over an
    interval within 1e9 m that holds 1e4 pieces at most on average) and the same with one
    of debris_per_metre, x_min and x_max made wrong: (valid, (wrong, name))."""
    size = draw(st.floats(1e-4, 0.3))
    per_metre = draw(st.floats(0, 0.999)) / (3 * size)
    width = draw(st.floats(0, 1)) * min(1e3, 1e4 / per_metre if per_metre else 1e3)
    lo = draw(st.floats(-1e9, 1e9 - 1e3))
    valid = (per_metre, size, lo, lo + width)
    wrong = draw(st.sampled_from(["debris_per_metre", "x_min", "x_max"]))
    if wrong == "debris_per_metre":
        bad = draw(st.sampled_from([-1.0, math.nan, math.inf, 1.01 / (3 * size)]))
        made_wrong = (bad, size, lo, lo + width)
    elif wrong == "x_min":
        bad = draw(st.sampled_from([math.nan, -math.inf, -1.1e9, lo + width + 1.0]))
        made_wrong = (per_metre, size, bad, lo + width)
    else:
        # Beyond 1e9 m, or more than 1e7 pieces: 1e8 m at 11 a metre of 5 mm.
        bad = draw(st.sampled_from([math.nan, math.inf, 1.1e9, "pieces"]))
        made_wrong = (per_metre, size, lo, bad) if bad != "pieces" else (11.0, 0.005, 0.0, 1e8)
    return valid, (made_wrong, wrong)


def lay_out(per_metre, size, lo, hi):
    return pf.debris_layout(ENDLESS.replace(debris_per_metre=per_metre, debris_size=size), lo, hi)


# Every example lays a valid field out (about 1e4 pieces at most, finite) and
# refuses the same with one argument made wrong, by that name, besides the
# unconstrained draw: both branches in each passing example; the floors are
# nine tenths of the 60.
@reaches(laid=54, refused=54)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    layout=layouts(),
    lo=st.floats(allow_nan=True, allow_infinity=True),
    width=st.floats(allow_nan=True, allow_infinity=True),
    per_metre=st.floats(allow_nan=True, allow_infinity=True),
    size=st.floats(1e-4, 0.3),
)
def test_any_interval_and_density_is_laid_out_or_refused_by_name(
    layout, lo, width, per_metre, size
):
    (good, (bad, name)) = layout
    xy = lay_out(*good)
    assert xy.shape[1] == 2 and np.all(np.isfinite(xy)) and len(xy) <= 1e7
    assert np.all((xy[:, 0] >= good[2]) & (xy[:, 0] < good[3]))
    reached("laid")
    with pytest.raises(ValueError, match=rf"^{name}: "):
        lay_out(*bad)
    reached("refused")
    try:
        s = ENDLESS.replace(debris_per_metre=per_metre, debris_size=size)
        xy = pf.debris_layout(s, lo, lo + width)
    except ValueError as exc:
        assert str(exc).split(":")[0] in {
            "debris_per_metre",
            "debris_size",
            "debris_count",
            "x_min",
            "x_max",
        }, exc
        return
    assert xy.shape[1] == 2 and np.all(np.isfinite(xy))
    assert len(xy) <= 1e7
