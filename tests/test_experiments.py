"""The experiments as data, and the statistics, on hand-made episodes."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import pfpendulum as pf
from pfpendulum import _outcome as oc
from pfpendulum import _stats as st
from pfpendulum._laws import LAWS, LITERAL, PF_VARIANT
from pfpendulum.paper import claims, figures, report, runner
from pfpendulum.paper import experiments as ex
from pfpendulum.paper import grounds as gr
from pfpendulum.paper.cells import Cell, Study
from pfpendulum.paper.config import Config
from pfpendulum.paper.results import Results


def fake_episode(end_time, reason, angle=0.1, estimate=None, duration=20.0, dt=0.02):
    """An Episode-like object: the arrays and scenario fields that outcome() reads."""
    t = np.arange(round(end_time / dt) + 1) * dt
    phi = np.full(t.size, angle, dtype=float)
    est = np.full(t.size, np.nan) if estimate is None else np.full(t.size, estimate)
    p = np.linspace(0.0, 2.0, t.size)
    return SimpleNamespace(
        time=t,
        angle=phi,
        angle_estimate=est,
        force_estimate=np.full(t.size, np.nan),
        cart_position=p,
        cart_velocity=np.full(t.size, 2.0 / max(end_time, dt)),
        debris_contacts=np.zeros(t.size, dtype=np.int64),
        distance_travelled=2.0,
        max_speed=2.0 / max(end_time, dt),
        end_reason=reason,
        scenario=SimpleNamespace(
            duration=duration,
            angle_input="abs",
            pole_half_length=0.5,
            plant="analytic",
            debris_size=0.005,
        ),
    )


def test_wilson_interval_against_hand_computed_values():
    # 7/10, z = 1.96: centre (0.7 + 0.19208) / 1.38416 = 0.64450, half-width
    # 1.96 / 1.38416 * sqrt(0.021 + 0.009604) = 0.24772. (z = 1.95996 moves
    # these by about 1e-5.)
    lo, hi = st.wilson_interval(7, 10)
    assert lo == pytest.approx(0.39678, abs=3e-5)
    assert hi == pytest.approx(0.89222, abs=3e-5)
    # 0/20: the interval is [0, z^2 / (n + z^2)] = [0, 3.8415 / 23.8415].
    lo, hi = st.wilson_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.16113, abs=2e-5)
    lo, hi = st.wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(1 - 0.16113, abs=2e-5)
    # The interval holds the proportion itself, to the last bit.
    for n in range(1, 41):
        for k in range(n + 1):
            lo, hi = st.wilson_interval(k, n)
            assert lo <= k / n <= hi, (k, n)
    with pytest.raises(ValueError):
        st.wilson_interval(3, 2)
    with pytest.raises(ValueError):
        st.wilson_interval(0, 0)


def test_survival_of_hand_made_episodes():
    eps = [
        fake_episode(1.0, "fallen"),
        fake_episode(2.0, "fallen"),
        fake_episode(2.0, "off_track"),
        fake_episode(20.0, "duration"),
        fake_episode(20.0, "duration"),
    ]
    s = st.survival([oc.outcome(e) for e in eps])
    assert (s.n, s.survived, s.rate) == (5, 2, 0.4)
    assert s.rate_ci == pytest.approx(st.wilson_interval(2, 5))
    assert s.reasons == {"fallen": 2, "off_track": 1}
    # End times 1, 2, 2, 20, 20: the median is 2 s.
    assert s.median_end == pytest.approx(2.0) and not s.median_censored
    lo, hi = s.median_end_ci
    assert 1.0 <= lo <= 2.0 <= hi <= 20.0
    # Kaplan-Meier: 1 - 1/5 = 0.8 after 1 s, 0.8 * (1 - 2/4) = 0.4 after 2 s.
    np.testing.assert_allclose(s.km_time, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(s.km_survival, [1.0, 0.8, 0.4])
    # The curve a figure draws holds the last value to the duration.
    t, surv = s.km_curve()
    np.testing.assert_allclose(t, [0.0, 1.0, 2.0, 20.0])
    np.testing.assert_allclose(surv, [1.0, 0.8, 0.4, 0.4])
    assert s.rms_angle == pytest.approx(0.1)
    assert math.isnan(s.mean_estimation_error)


def test_half_surviving_gives_a_censored_median():
    # Issue 21, item 6: with exactly 10 of 20 up the report printed the sample
    # median, 15.0 s (the midpoint of the last fall and the duration), a time
    # at which nothing ended. S(t) = 1/2 from the last fall on, so the median
    # is censored and the report says "≥ the last fall".
    eps = [fake_episode(10.0, "fallen")] * 10 + [fake_episode(20.0, "duration")] * 10
    s = st.survival([oc.outcome(e) for e in eps])
    assert s.median_end == pytest.approx(15.0)  # the sample median, no estimate
    assert s.median_censored and s.last_failure == 10.0
    assert claims.fmt_time(s) == "median end ≥ 10.00 s (half survive)"
    # One fewer up: 11 falls, the 10th and 11th end times are 10 and 12 s.
    eps[10] = fake_episode(12.0, "fallen")
    s = st.survival([oc.outcome(e) for e in eps])
    assert not s.median_censored and s.median_end == pytest.approx(11.0)
    assert claims.fmt_time(s).startswith("median end 11.00 s [")
    # One more up: above the duration.
    eps[10] = eps[9] = fake_episode(20.0, "duration")
    s = st.survival([oc.outcome(e) for e in eps])
    assert s.median_censored and claims.fmt_time(s) == "median end > 20 s"


def test_kaplan_meier_with_censoring_before_the_end():
    # Failures at 1 and 3, one censored at 2, one at 4: S = 3/4 after 1, then
    # at 3 two are at risk and one fails: 3/4 * 1/2 = 3/8.
    t, s = st.kaplan_meier([1.0, 2.0, 3.0, 4.0], [True, False, True, False])
    np.testing.assert_allclose(t, [0.0, 1.0, 3.0])
    np.testing.assert_allclose(s, [1.0, 0.75, 0.375])


def test_estimation_error_is_against_the_absolute_angle():
    e = fake_episode(1.0, "fallen", angle=-0.2, estimate=0.15)
    o = oc.outcome(e)
    assert o.mean_estimation_error == pytest.approx(0.05)
    assert math.isnan(o.error_near_zero) and o.error_away_from_zero == pytest.approx(0.05)
    assert not o.survived and o.end_time == pytest.approx(1.0)
    # The analytic plant has no debris to be near.
    assert o.fraction_near_debris == 0.0 and o.contacts_per_second == 0.0
    assert o.final_distance == pytest.approx(2.0) and o.distance_travelled == 2.0
    curve = runner.mean_error_curve([e, fake_episode(0.5, "fallen", estimate=0.1)], 60)
    assert curve.shape == (60,)
    assert curve[0] == pytest.approx(0.025) and curve[40] == pytest.approx(0.05)
    assert np.all(np.isnan(curve[51:]))


def test_fraction_near_debris_against_a_brute_force_count():
    s = pf.Scenario(debris_layout="endless", debris_per_metre=0.7, debris_size=0.01, seed=4)
    xs = pf.debris_layout(s, -5.0, 25.0)[:, 0]
    # Rows at every piece, halfway between neighbours, and at random.
    rng = np.random.default_rng(0)
    p = np.concatenate([xs[xs > 0], (xs[1:] + xs[:-1])[xs[1:] > 0] / 2, rng.uniform(0, 20, 300)])
    e = SimpleNamespace(scenario=s, cart_position=p)
    reach = oc.CART_FOOTPRINT + 0.5 * s.debris_size
    expected = np.mean(np.min(np.abs(p[:, None] - xs[None, :]), axis=1) < reach)
    assert 0.1 < expected < 0.9
    assert oc.fraction_near_debris(e) == pytest.approx(expected, abs=1e-12)
    # A patch far behind the cart is never near.
    far = SimpleNamespace(scenario=pf.Scenario(seed=4), cart_position=np.full(10, 50.0))
    assert oc.fraction_near_debris(far) == 0.0


def test_contacts_per_second_counts_new_pairs():
    e = SimpleNamespace(
        time=np.arange(6) * 0.5, debris_contacts=np.array([0, 1, 1, 2, 0, 1], dtype=np.int64)
    )
    # Rises 0->1, 1->2 and 0->1: three new pairs over 2.5 s.
    assert oc.contacts_per_second(e) == pytest.approx(3 / 2.5)


def test_verdict_rules_use_the_wilson_interval():
    def surv(k, n):
        return st.survival(
            [
                oc.outcome(fake_episode(20.0 if i < k else 1.0, "duration" if i < k else "fallen"))
                for i in range(n)
            ]
        )

    assert claims.mostly_survives(surv(20, 20)) and not claims.mostly_fails(surv(20, 20))
    assert not claims.mostly_survives(surv(3, 3))  # [0.44, 1]: three runs are not enough
    assert claims.mostly_fails(surv(0, 20))
    assert not claims.mostly_survives(surv(10, 20)) and not claims.mostly_fails(surv(10, 20))


def test_paper_settings_and_their_scenarios():
    config = Config(seeds=4, duration=3.0)
    settings = ex.paper_settings(config)
    assert [s.key for s in settings] == [
        "eom_no_debris",
        "eom_22x5mm",
        "pf_22x5mm",
        "pf_more5mm",
        "pf_more10mm",
        "pf_large",
    ]
    figures = [f for s in settings for f in s.figures]
    assert figures == [f"{n:02d}" for n in (*range(6, 13), *range(15, 21))]
    pf22 = ex.setting_scenarios(settings[2], LAWS["pf"], config)
    assert [s.seed for s in pf22] == [0, 1, 2, 3]
    literal = pf22[0]
    # The literal law is Scenario's defaults, apart from the duration.
    assert literal == pf.Scenario(duration=3.0)
    variant = ex.setting_scenarios(settings[2], LAWS["pf-variant"], config, plant="analytic")[0]
    assert (variant.force_sign, variant.hinge_damping, variant.plant) == (
        "flipped",
        0.2,
        "analytic",
    )
    none = ex.setting_scenarios(settings[0], LAWS["eom"], config)[0]
    assert (none.controller, none.debris_count) == ("eom", 0)
    thirty = Config(more_count=30)
    more = ex.setting_scenarios(ex.paper_settings(thirty)[4], LAWS["pf"], thirty)[0]
    assert (more.debris_count, more.debris_size) == (30, 0.010)
    assert settings[5].debris_size > 0.010 and settings[5].figures == ()


def test_particle_sweep_and_ablation_counts():
    config = Config(seeds=2, particle_trials=5, particle_seeds=6)
    fig5 = ex.particle_scenarios(config, LAWS["pf"])
    assert sorted(cell.particles for cell in fig5) == [50, 100, 500]
    assert all(len(v) == 6 for v in fig5.values())
    assert [s.n_particles for s in fig5[Cell.particle_count(LAWS["pf"], 100)]] == [100] * 6
    # At K = 500 (the default) Fig. 5's cells are experiment 1's pf setting, on
    # the patch and on the endless field: the runner runs those Scenarios once.
    pf22 = next(s for s in ex.paper_settings(config) if s.key == ex.FIG5_SETTING)
    for ground in (gr.PATCH, gr.ENDLESS):
        for law in (LAWS["pf"], LAWS["pf-variant"]):
            cells = ex.particle_scenarios(config, law, ground)
            same = ex.setting_scenarios(pf22, law, config, ground=ground)
            assert cells[Cell.particle_count(law, 500, ground)][:2] == same
    endless = ex.particle_scenarios(config, LAWS["pf"], gr.ENDLESS)
    first = endless[Cell.particle_count(LAWS["pf"], 50, gr.ENDLESS)][0]
    assert (first.debris_layout, first.debris_per_metre, first.debris_size) == (
        "endless",
        11.0,
        0.005,
    )
    with pytest.raises(ValueError, match="particle_trials"):
        Config(particle_trials=6, particle_seeds=5)
    config = Config(seeds=2, side_seeds=3, particle_trials=5)
    sweep = ex.sweep_scenarios(config)
    laws = ex.SWEEP_LAWS + ex.PHYSX_SWEEP_LAWS
    assert len(sweep) == sum(len(law.sizes(config.sweep_sizes)) for law in laws)
    # The PhysX rows leave out the pieces that pile up under the skids.
    pfv = LAWS["pf-variant"]
    physx2 = ex.PHYSX_SWEEP_LAWS[0]
    assert physx2.label == "pf variant, physx2"
    assert physx2.cell(gr.ENDLESS, 0.0025) not in sweep
    assert Cell.size(pfv, gr.ENDLESS, 0.0025) in sweep
    assert ex.count(sweep.values()) == len(sweep) * 3
    assert sweep[Cell.size(pfv, gr.ENDLESS, 0.0)][0].debris_per_metre == 0
    lqr = sweep[Cell.size(LAWS["lqr"], gr.ENDLESS, 0.02)][0]
    assert (lqr.debris_size, lqr.debris_layout, lqr.debris_per_metre) == (0.02, "endless", 11.0)
    assert sweep[physx2.cell(gr.ENDLESS, 0.005)][0].world_preset == "physx2"
    patch = ex.sweep_scenarios(config, gr.PATCH)
    assert len(patch) == len(ex.PATCH_SWEEP_LAWS) * len(config.sweep_sizes)
    assert patch[Cell.size(pfv, gr.PATCH, 0.01)][0].debris_count == 22
    assert patch[Cell.size(pfv, gr.PATCH, 0.01)][0].debris_layout == "patch"
    density = ex.density_scenarios(config)
    assert density[Cell.density(pfv, 44.0)][0].debris_per_metre == 44.0
    assert density[Cell.density(pfv, 44.0)][0].debris_size == 0.005
    ablation = ex.ablation_scenarios(config)
    assert len(ablation) == 4 * len(ex.PF_VARIANT_FIXES)
    undone = ablation[Cell.ablation("pf_22x5mm", pfv, "sign flip", gr.ENDLESS)][0]
    assert (undone.force_sign, undone.hinge_damping) == ("as_written", 0.2)
    assert undone.debris_layout == "endless" and undone.debris_per_metre == 11.0


def test_grounds_put_each_setting_on_its_debris():
    config = Config(seeds=1)
    pf22 = ex.paper_settings(config)[2]
    by_ground = {
        g.key: ex.setting_scenarios(pf22, pf22.variant, config, ground=g.key)[0] for g in gr.GROUNDS
    }
    assert by_ground["patch"].debris_layout == "patch"
    assert by_ground["patch"].debris_count == 22
    for key in ("endless", "endless_physx2", "endless_physx3", "endless_5m"):
        assert by_ground[key].debris_layout == "endless"
        assert by_ground[key].debris_per_metre == 22 / gr.PATCH_WIDTH
    assert by_ground["endless_physx2"].world_preset == "physx2"
    assert by_ground["endless_physx3"].world_preset == "physx3"
    # The ground's 5 m track overrides the variant's unbounded one.
    assert by_ground["endless"].track_half_length == 1e6
    assert by_ground["endless_5m"].track_half_length == 5.0
    lqr = ex.setting_scenarios(pf22, LAWS["lqr"], config, ground="endless")[0]
    assert (lqr.controller, lqr.hinge_damping) == ("lqr", 0.2)
    assert [g.key for g in pf22.grounds(LAWS["lqr"])] == list(ex.LQR_GROUNDS)


def test_config_refuses_bad_sizes():
    with pytest.raises(ValueError, match="seeds"):
        Config(seeds=0)
    with pytest.raises(ValueError, match="duration"):
        Config(duration=0.0)
    assert Config.quick().seeds < Config.default().seeds


def test_f1_is_eq_5_from_the_core():
    # Eq (5) in the form DESIGN.md gives, 0.806314 phi (2 pi - phi): the
    # paper's 6-digit coefficients agree with it to 6 digits.
    phi = np.linspace(-1.0, 7.0, 81)
    np.testing.assert_allclose(pf.f1(phi), 0.806314 * phi * (2 * np.pi - phi), rtol=1e-6, atol=1e-5)
    assert pf.f1(0.0) == 0.0
    # Zero at 2 pi up to the rounding of the slope 5.06622 (at most 5e-6).
    assert abs(pf.f1(2 * np.pi)) <= 2 * np.pi * 5e-6
    # Floats give floats; an array keeps its shape, element by element.
    assert isinstance(pf.f1(0.3), float)
    grid = phi.reshape(9, 9)
    out = pf.f1(grid)
    assert out.shape == (9, 9) and out[2, 3] == pf.f1(float(grid[2, 3]))
    assert pf.f1([0.1, 0.2]).tolist() == [pf.f1(0.1), pf.f1(0.2)]


def test_pole_offset_is_l_sin_phi_from_the_core():
    phi = np.linspace(-np.pi, np.pi, 41)
    np.testing.assert_allclose(pf.pole_offset(phi, 0.5), 0.5 * np.sin(phi), rtol=1e-15, atol=1e-16)
    assert pf.pole_offset(math.pi / 2, 2.0) == pytest.approx(2.0, rel=1e-15)
    series = figures.series(fake_episode(1.0, "fallen", angle=0.2))
    assert series["pole_offset"] == pytest.approx(0.5 * math.sin(0.2), rel=1e-15)


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda: pf.f1(float("nan")), ValueError, r"^phi: must be finite"),
        (lambda: pf.f1([0.1, float("inf")]), ValueError, r"^phi\[1\]: must be finite"),
        (lambda: pf.f1(np.array([[0.0, 0.1], [np.nan, 0.2]])), ValueError, r"^phi\[1, 0\]"),
        (lambda: pf.f1(1e200), ValueError, r"^phi: f1 overflows"),
        (lambda: pf.f1(True), TypeError, r"^phi"),
        (lambda: pf.f1([True, False]), TypeError, r"^phi"),
        (lambda: pf.f1("0.1"), TypeError, r"^phi"),
        (lambda: pf.f1([[0.1], [0.1, 0.2]]), TypeError, r"^phi"),
        (lambda: pf.pole_offset(0.1, 0.0), ValueError, r"^pole_half_length"),
        (lambda: pf.pole_offset(0.1, float("nan")), ValueError, r"^pole_half_length"),
        (lambda: pf.pole_offset([0.1, float("nan")], 0.5), ValueError, r"^phi\[1\]"),
    ],
)
def test_f1_and_pole_offset_refuse_bad_input_by_name(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_force_correlation_uses_the_control_steps_only():
    """The last row of an episode that blew up holds a non-finite state and no
    estimate: the measure leaves it out instead of passing it to f1."""
    e = fake_episode(1.0, "non_finite")
    e.angle = np.linspace(-0.3, 0.3, e.time.size)
    e.force_estimate = 3.0 * pf.f1(np.abs(e.angle)) + 1.0
    e.angle[-1], e.force_estimate[-1] = np.nan, np.nan
    assert oc.outcome(e).force_estimate_correlation == pytest.approx(1.0, abs=1e-12)


ERROR_STUDIES = (Study.PARTICLES, Study.ESTIMATOR_PARTICLES)


def fake_results(config):
    """Results of a run in which every batch is 20 survivors, without running it."""
    up = st.survival([oc.outcome(fake_episode(20.0, "duration")) for _ in range(20)])
    cells = runner.batches(config)
    return Results(
        config=config,
        settings=ex.paper_settings(config),
        survival=dict.fromkeys(cells, up),
        curves={},
        errors={c: np.full(20, np.nan) for c in cells if c.study in ERROR_STUDIES},
        episodes={},
    )


def claim_rows(text):
    """The rows of the claims' table (the report's first table)."""
    table = text.split("## Rules")[0]
    return [
        line.split(" | ") for line in table.splitlines() if line.startswith("| ") and "**" in line
    ]


def test_the_report_renders_whatever_claims_holds(monkeypatch):
    config = Config(seeds=2)
    res = fake_results(config)
    listed = claims.claims(config)
    rows = claim_rows(report.render(res, []))
    assert [r[0].removeprefix("| ") for r in rows] == [c.ref for c in listed]
    # Every batch holds the pole 20/20 with no estimate at all: the claims that the
    # pole is held are reproduced under the literal law, those that it is lost
    # (or that pf beats eom) are not, and so are none of the estimate's
    # (test_report_verdicts_where_the_answer_is_known has the worlds in between).
    held = {"Figs 6-7", "Figs 10-11", "Figs 15-17", "Figs 18-20"}
    for r in rows:
        ref = r[0].removeprefix("| ")
        expected = "reproduced" if ref in held else "not reproduced"
        # The sweep and Fig. 5's study run on the endless field and the patch only.
        others = ["-"] * 3 if ref in ("VII", "Fig. 5") else [expected] * 3
        assert [r[-5], *r[-4:-1], r[-1].removesuffix(" |")] == [
            f"**{expected}**",
            expected,
            *others,
        ], ref
    # Adding a claim is one entry: it is rendered with its measure and verdict rule.
    extra = claims.Claim(
        "Fig. 99",
        "a claim added for this test",
        PF_VARIANT,
        "paper",
        "pf_22x5mm",
        lambda r, interp, ground: f"measured under {interp} on {ground}",
        lambda r, interp, ground: interp != LITERAL and ground != gr.PATCH,
    )
    monkeypatch.setattr(report, "claims", lambda c: [*listed, extra])
    rows = claim_rows(report.render(res, []))
    assert len(rows) == len(listed) + 1
    assert rows[-1][1:4] == [
        "a claim added for this test",
        "measured under literal on endless",
        "*pf variant*: measured under pf variant on endless",
    ]
    assert rows[-1][5] == "**reproduced only under pf variant**"
    # Its verdict on the patch stands beside it.
    assert rows[-1][6] == "not reproduced"


def results_where(config, up, error):
    """Results of a run in which each batch is 20 episodes that all hold the pole
    for 20 s (``up(cell)``) or all fall at 0.5 s, with |φ̂ − φ| = ``error(cell)``
    at every step (|φ| = 0.1 rad throughout: never near 0) and no force estimate."""
    made = {}

    def survival(cell):
        key = (up(cell), error(cell))
        if key not in made:
            end, reason = (20.0, "duration") if key[0] else (0.5, "fallen")
            e = fake_episode(end, reason, angle=0.1, estimate=0.1 + key[1])
            made[key] = st.survival([oc.outcome(e)] * 20)
        return made[key]

    cells = runner.batches(config)
    return Results(
        config=config,
        settings=ex.paper_settings(config),
        survival={cell: survival(cell) for cell in cells},
        curves={},
        errors={c: np.full(20, error(c)) for c in cells if c.study in ERROR_STUDIES},
        episodes={},
    )


def literal_falls(cell):
    """The literal laws fall everywhere, the variants and the LQR hold, and the
    pf variant falls without any one of its fixes (every ablation falls)."""
    return cell.study is not Study.ABLATION and cell.law.interpretation != LITERAL


def debris_fells_every_law(cell):
    """Every law holds the pole where there is no debris, and falls where there is."""
    if cell.plant == "analytic":
        return True
    if cell.study is Study.SWEEP:
        return cell.debris_size == 0
    if cell.study is Study.DENSITY:
        return cell.debris_per_metre == 0
    return cell.setting == "eom_no_debris"  # Fig. 5's K study runs over 22 x 5 mm


def pf_holds_up_to_10_mm(cell):
    """Only the pf laws hold, literal or not, and only over pieces up to 10 mm
    (the "> 10 mm" setting is 15 mm)."""
    if cell.law.controller != "pf":
        return False
    if cell.study is Study.SWEEP:
        return cell.debris_size <= 0.010
    return cell.setting != "pf_large"


NEEDS = " (needs: sign flip, hinge damping, unbounded track)"
ONLY_PF, ONLY_EOM, NO, YES = (
    "reproduced only under pf variant",
    "reproduced only under eom variant",
    "not reproduced",
    "reproduced",
)


@pytest.mark.parametrize(
    "up, falls_with_k, expected",
    [
        # Fig. 5 and the estimate hold only where the pole is up (error 0.005 rad,
        # falling with K; 0.2 rad where it falls); no run is near φ = 0 and none
        # estimates the force, so those two claims never hold. The fixes that the
        # pf variant needs are listed where its ablation ran (endless, patch).
        (
            literal_falls,
            True,
            {
                "Fig. 5": [ONLY_PF] * 2 + ["-"] * 3,  # run on the endless field and patch
                "Figs 6-7": [ONLY_EOM] * 5,
                "Figs 8-9": [NO] * 5,  # the variant holds over debris too
                "Figs 10-11": [ONLY_PF + NEEDS] * 2 + [ONLY_PF] * 3,
                "Fig. 10 tracks": [ONLY_PF] * 5,
                "Fig. 10 near 0": [NO] * 5,
                "Fig. 12, V-D": [NO] * 5,
                "Figs 15-17": [ONLY_PF + NEEDS] * 2 + [ONLY_PF] * 3,
                "Figs 18-20": [ONLY_PF + NEEDS] * 2 + [ONLY_PF] * 3,
                "VI-A": [NO] * 5,  # nothing held over 10 mm is lost over 15 mm
                "VII": [NO] * 2 + ["-"] * 3,  # pf and eom variants alike everywhere
            },
        ),
        (
            debris_fells_every_law,
            False,
            {
                "Fig. 5": [NO] * 2 + ["-"] * 3,  # over debris: every K falls, same error
                "Figs 6-7": [YES] * 5,
                "Figs 8-9": [YES] * 5,  # lost over 22 pieces, held without
                "Figs 10-11": [NO] * 5,
                "Fig. 10 tracks": [NO] * 5,
                "Fig. 10 near 0": [NO] * 5,
                "Fig. 12, V-D": [NO] * 5,
                "Figs 15-17": [NO] * 5,
                "Figs 18-20": [NO] * 5,
                "VI-A": [NO] * 5,  # never held over 10 mm
                "VII": [NO] * 2 + ["-"] * 3,  # alike at every size
            },
        ),
        (
            pf_holds_up_to_10_mm,
            True,
            {
                "Fig. 5": [YES] * 2 + ["-"] * 3,
                "Figs 6-7": [NO] * 5,
                "Figs 8-9": [NO] * 5,  # never held
                "Figs 10-11": [YES] * 5,
                "Fig. 10 tracks": [YES] * 5,
                "Fig. 10 near 0": [NO] * 5,
                "Fig. 12, V-D": [NO] * 5,
                "Figs 15-17": [YES] * 5,
                "Figs 18-20": [YES] * 5,
                "VI-A": [YES] * 5,  # held over 10 mm, lost over 15 mm
                "VII": [YES] * 2 + ["-"] * 3,  # 20/20 against 0/20 up to 10 mm
            },
        ),
    ],
)
def test_report_verdicts_where_the_answer_is_known(up, falls_with_k, expected):
    """Each claim's verdict on the five grounds (endless, patch, physx2, physx3,
    5 m track) of runs whose outcome is set by construction."""

    def error(cell):
        if not up(cell):
            return 0.2
        if cell.study is Study.PARTICLES and falls_with_k:
            return 0.5 / cell.particles  # 0.01, 0.005, 0.001 rad
        return 0.005

    res = results_where(Config(seeds=2), up, error)
    rows = claim_rows(report.render(res, []))
    names = [*expected]
    assert [r[0].removeprefix("| ") for r in rows] == [
        n.removesuffix(" tracks").removesuffix(" near 0") for n in names
    ]
    for name, r in zip(names, rows, strict=True):
        got = [r[-5].strip("*"), *r[-4:-1], r[-1].removesuffix(" |")]
        assert got == expected[name], name
    # The analytic plant's column: literal / variant survivors of the setting.
    analytic = {r[0].removeprefix("| "): r[-6] for r in rows}
    if up is literal_falls:
        assert analytic["Figs 10-11"] == analytic["Figs 6-7"] == "0/20 / 20/20"
    if up is debris_fells_every_law:
        assert analytic["VI-A"] == "20/20 / 20/20"
    assert analytic["Fig. 5"] == analytic["VII"] == "-"


def test_the_runners_progress_counts_each_episode_once_as_it_finishes():
    """run_batches calls ``progress(n)`` with the episodes finished since its
    last call: here, once an episode (run_episodes reports each), or once a
    chunk on an executor; the increments add up to the run's episodes, and the
    outcomes are the same either way."""
    from concurrent.futures import ThreadPoolExecutor

    cells = [Cell.paper("eom_no_debris", LAWS[name], "analytic") for name in ("eom", "pf")]
    batches = {
        cell: [
            pf.Scenario(plant="analytic", controller=cell.law.controller, seed=s) for s in range(3)
        ]
        for cell in cells
    }
    here: list[int] = []
    outcomes, kept = runner.run_batches(batches, threads=2, progress=here.append)
    assert here == [1] * 6 and kept == {}
    assert [len(v) for v in outcomes.values()] == [3, 3]
    chunked: list[int] = []
    with ThreadPoolExecutor(2) as pool:
        again, _ = runner.run_batches(batches, progress=chunked.append, executor=pool)
    assert sum(chunked) == 6 and all(n >= 1 for n in chunked)
    assert again == outcomes


def test_every_claim_reads_a_run_that_exists():
    config = Config()
    keys = {s.key: s for s in ex.paper_settings(config)}
    for c in claims.claims(config):
        if c.experiment == "paper":
            assert c.setting in keys and c.variant == keys[c.setting].variant.interpretation, c.ref
    with pytest.raises(ValueError, match=r"^setting"):
        claims.Claim("x", "y", PF_VARIANT, "sweep", "pf_22x5mm", str, bool)
