"""resample() and effective_sample_size() from Python."""

import numpy as np
import pytest

import pfpendulum as pf

SCHEMES = ["multinomial", "residual", "stratified", "systematic"]


def rule(w, positions):
    """The documented rule: the first j whose cumulative weight exceeds the position."""
    cdf = np.cumsum(np.asarray(w, float) / np.sum(w))
    return np.minimum(np.searchsorted(cdf, positions, side="right"), len(w) - 1)


def test_schemes_are_listed():
    assert sorted(pf.RESAMPLING_SCHEMES) == SCHEMES


@pytest.mark.parametrize("k", [1, 2, 5, 100, 1000])
def test_systematic_and_stratified_follow_the_rule_index_for_index(k):
    rng = np.random.default_rng(k)
    w = rng.random(k) ** 2
    u = rng.random()
    out = pf.resample(w, "systematic", uniforms=[u])
    assert out.dtype == np.int64 and out.shape == (k,)
    assert np.array_equal(out, rule(w, (u + np.arange(k)) / k))
    us = rng.random(k)
    out = pf.resample(w, "stratified", uniforms=us)
    assert np.array_equal(out, rule(w, (us + np.arange(k)) / k))


def test_multinomial_with_uniforms_uses_them_sorted():
    w = np.array([0.2, 0.3, 0.5])
    out = pf.resample(w, "multinomial", uniforms=[0.9, 0.1, 0.45])
    assert out.tolist() == rule(w, [0.1, 0.45, 0.9]).tolist() == [0, 1, 2]


def test_weights_are_normalised_first():
    w = np.array([1.0, 2.0, 7.0])
    assert np.array_equal(pf.resample(w, uniforms=[0.5]), pf.resample(w / 10, uniforms=[0.5]))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_weights_are_read_in_place_and_left_as_they_were(scheme):
    """A contiguous float64 array is read without a copy; it must come back
    unchanged, and a strided or integer array must give the same draw as its
    contiguous float64 copy."""
    rng = np.random.default_rng(3)
    w = rng.random(2001)
    before = w.copy()
    drawn = pf.resample(w, scheme, seed=4)
    assert np.array_equal(w, before)
    assert np.array_equal(drawn, pf.resample(before, scheme, seed=4))
    strided = w[::2]
    assert not strided.flags.c_contiguous
    assert np.array_equal(
        pf.resample(strided, scheme, seed=4),
        pf.resample(np.ascontiguousarray(strided), scheme, seed=4),
    )
    counts = np.arange(1, 40)
    assert np.array_equal(
        pf.resample(counts, scheme, seed=4), pf.resample(counts.astype(float), scheme, seed=4)
    )
    assert pf.effective_sample_size(strided) == pf.effective_sample_size(strided.copy())


@pytest.mark.parametrize("tiny", [5e-324, 1e-310, 1e-300])
def test_equal_weights_of_any_magnitude_give_one_offspring_each(tiny):
    """Regression (review): positions scaled by a subnormal sum were rounded to
    a few bits, and residual resampling's K / sum overflowed and never ended."""
    w = np.full(10, tiny)
    one_each = np.arange(10)
    assert np.array_equal(pf.resample(w, uniforms=[0.5]), one_each)
    assert np.array_equal(pf.resample(w, "stratified", uniforms=np.full(10, 0.5)), one_each)
    assert np.array_equal(pf.resample(w, "residual", seed=1), one_each)
    drawn = pf.resample(w, "multinomial", seed=1)
    assert np.all((drawn >= 0) & (drawn < 10)) and np.all(np.diff(drawn) >= 0)


def test_weights_summing_near_the_largest_float():
    """Sums near 1.8e308 are normalised first too: every scheme stays in range
    and equal weights give one offspring each."""
    w = np.full(10, 1.7e307)
    one_each = np.arange(10)
    assert np.array_equal(pf.resample(w, uniforms=[0.5]), one_each)
    assert np.array_equal(pf.resample(w, "residual", seed=1), one_each)
    for scheme in SCHEMES:
        drawn = pf.resample(w, scheme, seed=2)
        assert np.all((drawn >= 0) & (drawn < 10)) and np.all(np.diff(drawn) >= 0)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_every_scheme_is_unbiased(scheme):
    """Mean offspring counts over R seeded draws equal K·w within five standard
    errors; the multinomial variance K·w·(1-w) bounds every scheme's."""
    k, draws = 20, 4000
    rng = np.random.default_rng(1)
    w = rng.random(k) ** 3
    w /= w.sum()
    counts = np.zeros(k)
    for s in range(draws):
        counts += np.bincount(pf.resample(w, scheme, seed=s), minlength=k)
    mean = counts / draws
    se = np.sqrt(k * w * (1 - w) / draws)
    assert np.all(np.abs(mean - k * w) <= 5 * se + 1.0 / draws)


def test_residual_gives_each_particle_the_exact_floor_of_k_w_copies():
    """Residual resampling's deterministic part, in exact arithmetic: particle i
    gets at least floor(K w_i / sum w) copies (the floor of the exact rational
    value of the float weights, by fractions.Fraction), exactly that many when
    K w_i / sum w is whole (zero residual, so the remainder's draws never choose
    it), and at most its floor plus the remainder K - sum floor. Regression:
    counts were floored as computed, so 49 equal weights of 49.0 (49 · fl(1/49)
    = 1 - 2^-53) or of 1/49 got no deterministic copy, and every copy was drawn
    at random."""
    from fractions import Fraction

    rng = np.random.default_rng(12)
    cases = [np.full(49, 49.0), np.full(49, 1 / 49), np.full(10, 0.1), np.full(3, 1 / 3)]
    for k in (1, 2, 7, 49, 100, 1000):
        d = np.bincount(rng.integers(0, k, k), minlength=k)  # whole counts, sum k
        w = rng.random(k) ** 3
        w[:: max(2, k // 5)] = 0.0
        cases += [d / k, d * 0.3, rng.random(k), w, rng.random(k) * 1e-250]
    for w in cases:
        if not w.any():
            continue
        k = len(w)
        total = sum(Fraction(v) for v in w)
        exact = [k * Fraction(v) / total for v in w]
        floors = np.array([e.numerator // e.denominator for e in exact])
        whole = np.array([e.denominator == 1 for e in exact])
        remainder = k - floors.sum()
        for seed in range(3):
            counts = np.bincount(pf.resample(w, "residual", seed=seed), minlength=k)
            assert np.all(counts >= floors), (w, counts, floors)
            assert np.all(counts <= floors + remainder)
            assert np.array_equal(counts[whole], floors[whole]), (w, counts)


@pytest.mark.parametrize("scheme", ["stratified", "systematic"])
def test_stratified_and_systematic_pick_one_position_per_stratum(scheme):
    """One position in each stratum [j/K, (j+1)/K): output j is an index whose
    share [C_{i-1}, C_i) of the cumulative weights meets stratum j. With the
    positions scaled by the sum as the walk does (in its order of summation,
    np.cumsum's), that is C_{a_j} > (j/K) T and C_{a_j - 1} <= ((j+1)/K) T,
    exactly. Counts follow: stratified's strata inside a share always pick it
    and only those meeting it can, so |N_i - K w_i| < 2; systematic's positions
    are 1/K apart, so N_i is floor or ceil of K w_i: |N_i - K w_i| < 1."""
    rng = np.random.default_rng(5)
    bound = 2.0 if scheme == "stratified" else 1.0
    for k in (1, 3, 100, 1001):
        for w in (
            rng.random(k),
            rng.random(k) ** 8,
            np.where(rng.random(k) < 0.3, rng.random(k), 0),
        ):
            if not w.any():
                continue
            cdf = np.cumsum(w)
            total = cdf[-1]
            j = np.arange(k)
            for seed in range(4):
                a = pf.resample(w, scheme, seed=seed)
                assert np.all(cdf[a] > j / k * total)
                below = np.where(a > 0, cdf[np.maximum(a - 1, 0)], 0.0)
                assert np.all(below <= (j + 1) / k * total)
                counts = np.bincount(a, minlength=k)
                assert np.all(np.abs(counts - k * w / total) < bound + 1e-9)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_seeded_is_reproducible_and_sorted(scheme):
    w = np.linspace(0.0, 1.0, 200)
    a = pf.resample(w, scheme, seed=7)
    assert np.array_equal(a, pf.resample(w, scheme, seed=7))
    assert np.all(np.diff(a) >= 0) and a.min() >= 1 and a.max() < 200  # w[0] = 0


def test_unseeded_draws_differ():
    w = np.ones(1000)
    draws = {tuple(pf.resample(w, "multinomial")) for _ in range(3)}
    assert len(draws) == 3


@pytest.mark.parametrize("scheme", SCHEMES)
def test_indices_in_range_when_weights_sum_to_one_plus_minus_1e6(scheme):
    for total in (1 - 1e-6, 1 + 1e-6):
        w = np.full(1000, total / 1000)
        n = 1 if scheme == "systematic" else 1000
        out = pf.resample(w, scheme, uniforms=np.full(n, np.nextafter(1.0, 0.0)))
        assert out.min() >= 0 and out.max() <= 999


def test_effective_sample_size():
    assert pf.effective_sample_size([1.0, 1.0, 1.0, 1.0]) == pytest.approx(4.0)
    assert pf.effective_sample_size([0.0, 5.0]) == pytest.approx(1.0)
    w = np.array([0.5, 0.25, 0.25])
    assert pf.effective_sample_size(w) == pytest.approx(1 / np.sum(w**2))


@pytest.mark.parametrize(
    "weights",
    [[], [[0.5, 0.5]], [0.5, np.nan], [0.5, -0.1], [0.0, 0.0], [np.inf, 1.0]],
    ids=["empty", "2-D", "nan", "negative", "all-zero", "inf"],
)
def test_bad_weights_are_value_errors_naming_weights(weights):
    with pytest.raises(ValueError, match=r"^weights"):
        pf.resample(weights)
    with pytest.raises(ValueError, match=r"^weights"):
        pf.effective_sample_size(weights)


def test_bad_scheme_lists_the_valid_names():
    with pytest.raises(ValueError, match=r"^scheme.*'?\"?multinomial.*systematic"):
        pf.resample([1.0, 2.0], "bogus")


@pytest.mark.parametrize(
    "uniforms",
    [[1.0], [-0.1], [np.nan], [0.1, 0.2]],
    ids=["one", "negative", "nan", "two-for-systematic"],
)
def test_bad_uniforms(uniforms):
    with pytest.raises(ValueError, match=r"^uniforms"):
        pf.resample([0.5, 0.5], "systematic", uniforms=uniforms)


def test_uniforms_and_seed_together_is_an_error():
    with pytest.raises(ValueError, match=r"^uniforms"):
        pf.resample([0.5, 0.5], uniforms=[0.5], seed=1)


@pytest.mark.parametrize(
    "seed, exc, message",
    [
        (-1, ValueError, "must be at least 0, got -1"),
        (
            2**64,
            ValueError,
            r"too large: must be an integer in \[0, 2\*\*64\), got 18446744073709551616",
        ),
        (10**5000, ValueError, "too large: .* got an int of 16610 bits"),
        (1.5, TypeError, "must be an int, got float"),
        (True, TypeError, "must be an int, got bool"),
        (np.True_, TypeError, "must be an int, got bool"),
    ],
    ids=["negative", "2**64", "10**5000", "float", "True", "np.True_"],
)
def test_bad_seed(seed, exc, message):
    """Regression (issue 9): 2**64 and more were reported as "must be at least
    ..."; np.bool_ was taken as 0 or 1 where True was refused."""
    with pytest.raises(exc, match=r"^seed: " + message):
        pf.resample([0.5, 0.5], seed=seed)


def test_numpy_integers_are_seeds():
    w = np.ones(50)
    assert np.array_equal(
        pf.resample(w, "multinomial", seed=np.uint64(2**64 - 1)),
        pf.resample(w, "multinomial", seed=2**64 - 1),
    )
    assert np.array_equal(
        pf.resample(w, "multinomial", seed=np.int8(3)), pf.resample(w, "multinomial", seed=3)
    )


def test_non_numeric_weights_are_type_errors():
    with pytest.raises(TypeError, match=r"^weights"):
        pf.resample(["a", "b"])


def test_ess_is_scale_free_at_any_magnitude():
    """Regression (review): raw sums overflowed (NaN) or underflowed (0)."""
    assert pf.effective_sample_size([1e200, 1e200]) == pytest.approx(2.0)
    assert pf.effective_sample_size([1e-200, 1e-200]) == pytest.approx(2.0)
    assert pf.effective_sample_size([5e-324, 0.0]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "weights",
    [np.array([1 + 1j, 2.0]), ["0.5", "0.5"], [True, False], np.ma.array([1.0, 2.0], mask=[0, 1])],
    ids=["complex", "strings", "bools", "masked"],
)
def test_weights_that_numpy_would_coerce_are_type_errors(weights):
    """Regression (review): numpy's float conversion dropped imaginary parts,
    parsed strings, took booleans as 0/1 and ignored masks, silently."""
    with pytest.raises(TypeError, match=r"^weights"):
        pf.resample(weights)


def _model(**changes):
    eye = [[1.0]]
    fields = {"F": eye, "G": eye, "H": eye, "Q": eye, "R": eye, "m0": [0.0], "P0": eye}
    return pf.LinearGaussianModel(**{**fields, **changes})


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: pf.effective_sample_size([1.0, True]), "weights"),
        (lambda: pf.resample([0.5, np.True_]), "weights"),
        (lambda: pf.Scenario(lqr_q=(1, 1, True, 1)), "lqr_q"),
        (lambda: pf.Scenario(pf_angle_range=[0.0, np.bool_(True)]), "pf_angle_range"),
        (lambda: _model(F=[[True]]), "F"),
        (lambda: _model(m0=[0.0, True]), "m0"),
        (lambda: pf.kalman_filter(_model(), [0.1, [True]]), "ys"),
    ],
    ids=["ess", "resample", "lqr_q", "range", "matrix", "vector", "ys"],
)
def test_a_bool_among_numbers_is_refused_like_a_bare_one(call, name):
    """Regression (issue 21): numpy read [1.0, True] as [1.0, 1.0], so a bool
    inside a list or tuple passed where a bare True was refused; now each
    entry point refuses it by name."""
    with pytest.raises(TypeError, match=f"^{name}: .*bool"):
        call()
    # The same values without the bool are accepted (the refusal is the bool's).
    assert pf.effective_sample_size([1.0, 1.0]) == pytest.approx(2.0)
    assert pf.Scenario(lqr_q=(1, 1, 1, 1)).lqr_q == (1.0, 1.0, 1.0, 1.0)
