"""Scenario as a Python value: its one declaration's signature and help, hash and
equality, immutability, round trips, errors by name, and the generated files."""

import inspect
import pickle
import pydoc
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import pfpendulum as pf

ROOT = Path(__file__).resolve().parent.parent


def test_signature_is_keyword_only_with_every_field_and_its_default():
    sig = inspect.signature(pf.Scenario)
    assert list(sig.parameters) == pf.Scenario.fields()
    default = pf.Scenario()
    for name, p in sig.parameters.items():
        assert p.kind is inspect.Parameter.KEYWORD_ONLY, name
        assert p.default == getattr(default, name), name
    assert str(sig.parameters["plant"]) == "plant: Literal['analytic', 'world'] = 'world'"
    assert str(sig.parameters["pf_angle_range"]) == (
        "pf_angle_range: tuple[float, float] = (0.0, 0.5)"
    )


def test_help_names_every_field_with_its_doc():
    text = pydoc.render_doc(pf.Scenario, renderer=pydoc.plaintext)
    info = {f["name"]: f for f in pf.Scenario.field_info()}
    for name, f in info.items():
        assert f"{name}:" in text or f"{name} " in text, name
        # Each getter carries the field's doc (first words suffice: pydoc wraps).
        assert " ".join(f["doc"].split()[:3]) in " ".join(text.split()), name


def test_field_info_describes_every_field_once():
    info = pf.Scenario.field_info()
    assert [f["name"] for f in info] == pf.Scenario.fields()
    default = pf.Scenario().to_dict()
    for f in info:
        assert set(f) == {"name", "type", "default", "unit", "rule", "doc"}
        assert f["default"] == default[f["name"]]
        assert f["doc"], f["name"]


def test_generated_stub_and_field_table_are_up_to_date():
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "gen_scenario.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_hash_agrees_with_equality_signed_zero_included():
    """Regression: the hash was taken over repr, so -0.0 and 0.0 hashed apart."""
    a = pf.Scenario(initial_angular_velocity=0.0)
    b = pf.Scenario(initial_angular_velocity=-0.0)
    assert a == b and hash(a) == hash(b)
    assert len({a, b}) == 1
    c = pf.Scenario(initial_angular_velocity=1e-9)
    assert c != a and len({a, c}) == 2


def test_assignment_says_immutable_and_points_to_replace():
    s = pf.Scenario()
    with pytest.raises(AttributeError, match=r"immutable.*replace\(dt="):
        s.dt = 1
    with pytest.raises(AttributeError, match="immutable"):
        del s.dt
    with pytest.raises(AttributeError, match="immutable"):
        s.not_a_field = 1
    assert s.dt == 0.02


def test_round_trips_keep_every_field():
    t = pf.Scenario(
        plant="analytic",
        debris_count=7,
        force_limit=20.0,
        lqr_q=(1, 2, 3, 4),
        pf_resampling="residual",
        seed=2**64 - 1,
    )
    assert pickle.loads(pickle.dumps(t)) == t
    assert pf.Scenario.from_dict(t.to_dict()) == t
    assert t.replace() == t
    assert eval(repr(t), {"Scenario": pf.Scenario}) == t


def test_seed_none_draws_from_the_os_and_keeps_the_draw():
    a, b = pf.Scenario(seed=None), pf.Scenario(seed=None)
    assert isinstance(a.seed, int) and a.seed != b.seed
    # The drawn seed is the scenario's: the run repeats from it.
    assert pf.Scenario(seed=a.seed) == a


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: pf.Scenario.from_dict({1: 2}), TypeError, "field names must be str"),
        (lambda: pf.Scenario.from_dict(None), TypeError, "fields: must be a dict"),
        (lambda: pf.Scenario(nope=1), TypeError, "unknown field 'nope'"),
        (lambda: pf.Scenario(dt="0.1"), TypeError, "dt: must be a float"),
        (lambda: pf.Scenario(dt=True), TypeError, "dt: must be a float, got bool"),
        (lambda: pf.Scenario(dt=0), ValueError, "dt: must be finite and > 0"),
        (lambda: pf.Scenario(plant="moon"), ValueError, "plant: unknown plant .moon."),
        (lambda: pf.Scenario(lqr_q=(1, 2)), ValueError, "lqr_q: shape mismatch"),
        (lambda: pf.Scenario(substeps=0), ValueError, "substeps: must lie in"),
        (lambda: pf.Scenario(cart_ccd="on"), ValueError, "cart_ccd: unknown cart CCD .on."),
        (lambda: pf.Scenario(cart_ccd=True), TypeError, "cart_ccd: must be a str"),
        (lambda: pf.Scenario(seed=-1), ValueError, "seed: must be at least 0"),
        (lambda: pf.run_episodes(None), TypeError, "scenarios: must be an iterable"),
        (lambda: pf.run_episodes([1]), TypeError, r"scenarios\[0\]: must be a Scenario"),
        (lambda: pf.run_episode(None), TypeError, "scenario: must be a Scenario"),
        (lambda: pf.run_episodes([], progress=3), TypeError, "progress: must be callable"),
    ],
)
def test_bad_input_is_refused_by_name(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_each_cart_ccd_runs_and_only_the_world_heeds_it():
    """CART_CCDS are the values cart_ccd takes; each runs a world episode to a
    clean end, and each changes the run at 1 substep over the endless field
    (where pieces pass through the skids without CCD); the analytic plant has
    no debris and ignores it."""
    assert pf.CART_CCDS == ["off", "soft", "full"] and pf.Scenario().cart_ccd == "off"
    base = pf.Scenario(debris_layout="endless", duration=2.0, substeps=1, seed=1)
    runs = {c: pf.run_episode(base.replace(cart_ccd=c)) for c in pf.CART_CCDS}
    assert all(np.all(np.isfinite(e.angle)) and len(e) > 1 for e in runs.values())
    # Episodes compare their scenarios too: compare what was recorded.
    off = runs["off"].angle
    assert not np.array_equal(off, runs["soft"].angle)
    assert not np.array_equal(off, runs["full"].angle)
    analytic = base.replace(plant="analytic")
    a, b = pf.run_episode(analytic), pf.run_episode(analytic.replace(cart_ccd="full"))
    assert np.array_equal(a.angle, b.angle) and np.array_equal(a.cart_position, b.cart_position)


def test_huge_thread_counts_are_an_error_not_a_panic():
    """Regression: threads=2**62 raised 'chunk size must be non-zero' from a
    Rust panic (4 * workers wrapped round)."""
    s = pf.Scenario(plant="analytic", duration=0.1)
    for t in (2**62, 2**63, 1025):
        with pytest.raises(ValueError, match="threads"):
            pf.run_episodes([s], threads=t)


def test_scenarios_that_would_run_for_hours_are_refused_at_construction():
    """Regression: the step cap ignored solver iterations and bodies, so this
    world (thousands of hours) was accepted."""
    with pytest.raises(ValueError, match=r"^duration: .*cost model"):
        pf.Scenario(
            substeps=1000,
            solver_iterations=1000,
            debris_count=1000,
            debris_spread=(-1000.0, 1000.0),
            duration=800.0,
        )


def test_progress_reports_every_finished_episode_in_order():
    """``progress(done)`` once each episode finishes, with the count so far:
    1, 2, ..., n, and while the rest still run, not all at the end."""
    scenarios = [pf.Scenario(plant="analytic", duration=0.2, seed=s) for s in range(5)]
    seen = []
    eps = pf.run_episodes(scenarios, threads=2, progress=seen.append)
    assert len(eps) == 5
    assert seen == [1, 2, 3, 4, 5]
    # On one thread six equal episodes (about 40 ms each) finish one after
    # another: the first is reported after about a sixth of the batch's time.
    # Reports held back to the end would all come at its close; 0.6 of it
    # leaves room for a busy machine.
    world = [pf.Scenario(controller="lqr", duration=2.0, seed=s) for s in range(6)]
    start, at, seen = time.perf_counter(), [], []

    def record(done):
        at.append(time.perf_counter() - start)
        seen.append(done)

    pf.run_episodes(world, threads=1, progress=record)
    total = time.perf_counter() - start
    assert seen == [1, 2, 3, 4, 5, 6]
    assert at == sorted(at) and at[0] < 0.6 * total, (at, total)


def test_an_exception_in_progress_reaches_the_caller():
    def boom(done):
        raise RuntimeError("from progress")

    with pytest.raises(RuntimeError, match="from progress"):
        pf.run_episodes([pf.Scenario(plant="analytic", duration=0.2)], progress=boom)


def test_episode_to_dict_gives_numpy_arrays_and_scalars_and_pickles_exactly():
    e = pf.run_episode(pf.Scenario(duration=1.0, pose_every=10, seed=4))
    d = e.to_dict()
    for name in ("time", "angle", "force", "force_estimate", "debris_contacts", "pose_time"):
        assert isinstance(d[name], np.ndarray), name
    assert d["poses"].shape == (len(d["pose_time"]), len(d["body_kinds"]), 5)
    assert isinstance(d["end_reason"], str) and isinstance(d["fallen"], bool)
    assert d["scenario"] == e.scenario
    back = pickle.loads(pickle.dumps(e))
    assert back == e
    assert back.end_reason == e.end_reason and back.fall_time == e.fall_time
    np.testing.assert_array_equal(back.poses, e.poses)
    assert not back.angle.flags.writeable
    other = pf.run_episode(pf.Scenario(duration=1.0, pose_every=10, seed=5))
    assert other != e


def test_a_bad_episode_state_is_refused_not_stored():
    d = pf.run_episode(pf.Scenario(plant="analytic", duration=0.2)).to_dict()
    d["angle"] = d["angle"][:-1]
    with pytest.raises(ValueError, match="angle: expected"):
        pf.Episode._from_dict(d)


NUMERIC = [
    f["name"] for f in pf.Scenario.field_info() if f["type"] in ("float", "int", "int | None")
]


@pytest.mark.parametrize("field", NUMERIC)
@pytest.mark.parametrize("flag", [True, np.bool_(False)], ids=["bool", "np.bool_"])
def test_bools_are_refused_wherever_a_number_is_expected(field, flag):
    """One rule everywhere: True and np.bool_ are not numbers (np.bool_ was
    accepted as a count, a seed and a float)."""
    with pytest.raises(TypeError, match=f"^{field}: .*bool"):
        pf.Scenario(**{field: flag})


def test_a_recording_that_outgrows_memory_is_an_error_not_an_abort():
    """Regression: the recording was reserved in full, infallibly, at the
    start (80 bytes a row for duration / dt rows), so under a memory limit an
    accepted scenario aborted the interpreter even if the pole fell at once.
    It now grows as the episode runs, fallibly."""
    code = textwrap.dedent(
        """
        import resource
        import pfpendulum as pf
        falls = pf.Scenario(plant="analytic", controller="none", duration=1e5, dt=0.01)
        cheap = {"substeps": 1, "integrator": "euler"}
        holds = pf.Scenario(plant="analytic", controller="lqr", duration=1e5, dt=0.01, **cheap)
        resource.setrlimit(resource.RLIMIT_AS, (700 * 2**20, 700 * 2**20))
        print(pf.run_episode(falls).end_reason)
        try:
            pf.run_episode(holds)
        except (MemoryError, ValueError) as err:
            print(str(err).split(":")[0])
        """
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["fallen", "duration"]


def test_an_episode_that_ends_non_finite_with_frames_equals_its_pickle():
    """An episode whose plant diverges ends on its last finite state: its
    frames hold no NaN; equality is bit for bit."""
    s = pf.Scenario(plant="analytic", controller="eom", force_scale=1e300, pose_every=1)
    e = pf.run_episode(s)
    assert e.end_reason == "non_finite" and np.all(np.isfinite(e.poses))
    assert pickle.loads(pickle.dumps(e)) == e


@pytest.mark.parametrize("plant", ["analytic", "world"])
@pytest.mark.parametrize("force_scale", [1e308, -1e308])
def test_an_episode_that_ends_between_frames_records_its_last_row(plant, force_scale):
    """Regression (fuzzing): pose_every promises a frame at the last row, but an
    episode ending non_finite off the frame grid (here at row 1 of pose_every=3)
    recorded none there: 2 rows and 1 pose."""
    s = pf.Scenario(
        plant=plant,
        controller="eom",
        duration=0.1,
        debris_count=5,
        pose_every=3,
        force_scale=force_scale,
    )
    e = pf.run_episode(s)
    assert e.end_reason in ("non_finite", "fallen")
    assert e.pose_time[-1] == e.time[-1]
    k = np.rint(e.pose_time / s.dt).astype(int)
    expected = sorted({*range(0, len(e), 3), len(e) - 1})
    assert k.tolist() == expected
    assert np.all(np.isfinite(e.poses))
    np.testing.assert_allclose(e.poses[:, 0, 0], e.cart_position[k], atol=1e-12)


def test_episode_equality_is_the_cores_bit_for_bit_rule():
    """Episode == is the core's: bit for bit, so NaN equals NaN (every last row
    has a NaN force) and an episode equals itself and its round trip, while a
    change of one bit (the next float, or -0.0 for 0.0) makes them differ."""
    e = pf.run_episode(pf.Scenario(plant="analytic", duration=0.2, pose_every=2))
    assert np.isnan(e.force[-1])
    assert e == e and pf.Episode._from_dict(e.to_dict()) == e
    # Each array's getter reads the array to_dict names (one list, in the core).
    d = e.to_dict()
    for name, value in d.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(getattr(e, name), value, equal_nan=True), name
    assert len({id(getattr(e, n).base) for n in ("time", "angle", "force")}) == 1
    d = e.to_dict()
    d["angle"] = np.nextafter(d["angle"], np.inf)
    assert pf.Episode._from_dict(d) != e
    d = e.to_dict()
    d["cart_position"] = d["cart_position"].copy()
    d["cart_position"][0] = -0.0
    assert e.cart_position[0] == 0.0 and pf.Episode._from_dict(d) != e
    d = e.to_dict()
    d["force"] = np.where(np.isnan(d["force"]), 0.0, d["force"])
    assert pf.Episode._from_dict(d) != e
    assert e != "not an episode"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"force": np.zeros(3)}, "force: expected 11 rows like time"),
        ({"debris_contacts": [0] * 3}, "debris_contacts: expected 11 rows"),
        ({"debris_contacts": [-1] * 11}, r"debris_contacts: must lie in \[0, 2\*\*32\)"),
        ({"poses": np.zeros((5, 2, 5))}, r"poses: expected shape"),
        ({"body_kinds": ["cart", "pole", "comet"]}, "body_kinds"),
        ({"pose_time": None}, "poses: give both"),
        ({"end_reason": "bored"}, "end_reason"),
        ({"body_kinds": ["pole", "cart"]}, "body_kinds: a frame holds the cart, the pole"),
        ({"body_kinds": ["debris", "debris"]}, "body_kinds: a frame holds the cart, the pole"),
        ({"time": np.zeros(0)}, "time: an episode has at least one row"),
    ],
)
def test_an_inconsistent_episode_state_names_what_is_wrong(change, match):
    d = pf.run_episode(pf.Scenario(plant="analytic", duration=0.2, pose_every=2)).to_dict()
    assert len(d["time"]) == 11 and d["poses"].shape == (6, 2, 5)
    d.update(change)
    with pytest.raises(ValueError, match=match):
        pf.Episode._from_dict(d)
