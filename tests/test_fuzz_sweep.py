"""Property-based tests of pf.sweep, its grid (pfpendulum sweep) and
run_episodes' cancel: every argument, of any type or value, is accepted or
refused by name (TypeError/ValueError, never a PanicException), and an
accepted sweep returns what run_episodes does, in bounded time."""

from __future__ import annotations

import math
import threading
import warnings

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf
from pfpendulum._laws import LAWS
from pfpendulum._sweep import chunks, grid

pytest.importorskip("pandas")

anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.just(np.int64(3)),
    st.just(np.float64(2.0)),
    st.just(object()),
    st.lists(st.integers(), max_size=3),
    st.just({"plant": "world"}),
)

FIELDS = pf.Scenario.fields()
INFO = {f["name"]: f for f in pf.Scenario.field_info()}
# Cheap values: short episodes on the analytic plant unless the draw says otherwise.
field_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**64), max_value=2**64),
    st.sampled_from(["world", "analytic", "pf", "lqr", "endless", "patch", "", "x"]),
    st.none(),
    st.booleans(),
)


def refused_by_name(exc: Exception, names: list[str]) -> bool:
    return any(n in str(exc) for n in names)


THREE = [pf.Scenario(controller="eom", duration=0.04, seed=i) for i in range(3)]
THREE_EPISODES = pf.run_episodes(THREE)
ONE = [pf.Scenario(controller="eom", duration=0.04)]
ONE_EPISODES = pf.run_episodes(ONE)
BAD_COUNTS = [0, -1, True, np.True_, 1.5, "2", [2], 2**64]


def refused_naming(name, f):
    """f() must raise a TypeError or ValueError whose message starts with name."""
    try:
        f()
    except (TypeError, ValueError) as e:
        assert str(e).startswith(name), f"{name} is wrong, yet: {e}"
        reached("refused")
    else:
        raise AssertionError(f"{name} is wrong, yet accepted")


def check_chunk_size(chunk_size):
    try:
        got = pf.sweep(THREE, chunk_size=chunk_size, progress=False)
    except (TypeError, ValueError) as e:
        assert refused_by_name(e, ["chunk_size"])
        return
    assert chunk_size is None or (
        isinstance(chunk_size, int | np.integer)
        and not isinstance(chunk_size, bool)
        and 1 <= chunk_size <= chunks.MAX_CHUNK_SIZE
    )
    assert got == THREE_EPISODES
    return got


# Every example sweeps with a valid chunk size (None, 1-4 or the largest, a
# numpy int: the same episodes) and refuses a wrong one by name, besides an
# unconstrained value: each passing example reaches both branches; the
# floors are nine tenths of the 60.
@reaches(swept=54, refused=54)
@settings(max_examples=60, deadline=None)
@given(
    good=st.none() | st.integers(1, 4) | st.sampled_from([chunks.MAX_CHUNK_SIZE, np.int64(2)]),
    bad=st.sampled_from([*BAD_COUNTS, chunks.MAX_CHUNK_SIZE + 1]),
    chunk_size=anything,
)
def test_chunk_size_any_value(good, bad, chunk_size):
    assert check_chunk_size(good) is not None
    reached("swept")
    refused_naming("chunk_size", lambda: pf.sweep(THREE, chunk_size=bad, progress=False))
    check_chunk_size(chunk_size)


OTHER = ["executor", "summary", "progress", "threads"]
BAD_OTHER = {
    "executor": st.sampled_from([3, "local", object(), [None], True]),
    "summary": st.sampled_from([None, 1, 0, "yes", [True]]),
    "progress": st.sampled_from([None, 1, 0, "no", [False]]),
    "threads": st.sampled_from([*BAD_COUNTS, 1025]),
}


@st.composite
def other_arguments(draw):
    """Valid executor (None), summary, progress (bools, numpy's too) and
    threads (None, 1-4), and the same with one made wrong."""
    flag = st.booleans() | st.just(np.False_)
    valid = {
        "executor": None,
        "summary": draw(flag),
        "progress": draw(st.just(False) | st.just(np.False_)),  # no bar on stderr
        "threads": draw(st.none() | st.integers(1, 4)),
    }
    wrong = draw(st.sampled_from(OTHER))
    return valid, ({**valid, wrong: draw(BAD_OTHER[wrong])}, wrong)


# Every example sweeps with valid arguments (episodes, or a summary of one
# row) and refuses the same with one made wrong, by name, besides the
# unconstrained values: both branches in each passing example; the floors
# are nine tenths of the 60.
@reaches(swept=54, refused=54)
@settings(max_examples=60, deadline=None)
@given(
    args=other_arguments(),
    executor=anything,
    summary=anything,
    progress=anything,
    threads=anything,
)
def test_other_arguments_any_value(args, executor, summary, progress, threads):
    valid, (made_wrong, wrong) = args
    got = pf.sweep(ONE, **valid)
    assert len(got) == 1 and (valid["summary"] or got == ONE_EPISODES)
    reached("swept")
    refused_naming(wrong, lambda: pf.sweep(ONE, **made_wrong))
    try:
        pf.sweep(ONE, executor=executor, summary=summary, progress=progress, threads=threads)
    except (TypeError, ValueError) as e:
        assert refused_by_name(e, OTHER)
        return
    assert executor is None
    assert isinstance(summary, bool) and isinstance(progress, bool)


# Cheap valid fields of a mapping, and a wrong value for some (an unknown
# field name is wrong too).
CHEAP_FIELDS = {
    "plant": st.sampled_from(["analytic", "world"]),
    "controller": st.sampled_from(pf.CONTROLLERS),
    "duration": st.floats(0.02, 0.06),
    "seed": st.integers(0, 2**64 - 1),
    "n_particles": st.integers(1, 50),
    "sensor_noise": st.floats(0, 0.1),
}
WRONG_FIELDS = st.sampled_from(
    [
        ("plant", "x"),
        ("controller", 3),
        ("duration", -1.0),
        ("duration", np.nan),
        ("seed", -1),
        ("n_particles", 0),
        ("sensor_noise", np.inf),
        ("bogus", 1.0),
    ]
)
# (The analytic plant unless a draw says world: a world costs milliseconds.)
CHEAP_MAPPINGS = st.fixed_dictionaries({}, optional=CHEAP_FIELDS).map(
    lambda m: {"duration": 0.04, "plant": "analytic", **m}
)
WRONG_ITEMS = st.sampled_from([3, "x", None, [1.0], 2.5, {1: "plant"}])


@st.composite
def scenario_lists(draw):
    """0-3 Scenarios or mappings of cheap valid fields, as a list, a tuple or
    an iterator; and the same with one item made wrong: ("scenarios[i]", the
    list) for an item that is neither (or a mapping with a non-str key),
    ("unbuildable i", the list) for a mapping with a wrong field, or
    ("scenarios", a value) for something that is no iterable of them."""
    items = [draw(CHEAP_MAPPINGS) for _ in range(draw(st.integers(0, 3)))]
    items = [pf.Scenario(**m) if draw(st.booleans()) else m for m in items]
    form = draw(st.sampled_from(["list", "tuple", "iterator"]))
    kind = draw(st.sampled_from(["item", "unbuildable", "not iterable"]))
    if kind == "not iterable":
        return (items, form), ("scenarios", draw(st.sampled_from([3, "abc", {"plant": "world"}])))
    i = draw(st.integers(0, len(items)))
    if kind == "item":
        bad = draw(WRONG_ITEMS)
        name = f"scenarios[{i}]"
    else:
        field, value = draw(WRONG_FIELDS)
        bad, name = {"duration": 0.04, field: value}, f"unbuildable {i}"
    return (items, form), (name, [*items[:i], bad, *items[i:]])


def given_as(items, form):
    return {"list": list, "tuple": tuple, "iterator": iter}[form](items)


# Every example sweeps a valid list (its episodes are run_episodes' of the
# built Scenarios) and refuses one with an item made wrong (a TypeError
# naming scenarios[i] or scenarios, or a SweepError whose failures are
# exactly that item, the others run), besides the unconstrained values: both
# branches in each passing example; the floors are nine tenths of the 80.
@reaches(swept=72, refused=72)
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lists=scenario_lists(), scenarios=anything | st.lists(anything, max_size=4))
def test_scenarios_any_value(lists, scenarios):
    (items, form), (name, bad) = lists
    built = [i if isinstance(i, pf.Scenario) else pf.Scenario(**i) for i in items]
    assert pf.sweep(given_as(items, form), progress=False) == pf.run_episodes(built)
    reached("swept")
    if name.startswith("unbuildable"):
        with pytest.raises(pf.SweepError) as e, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the unbuildable mapping's warning
            pf.sweep(bad, progress=False)
        i = int(name.split()[1])
        assert list(e.value.failures) == [i] and f"scenarios[{i}]" in str(e.value)
        assert [r for j, r in enumerate(e.value.results) if j != i] == pf.run_episodes(built)
        reached("refused")
    else:
        refused_naming(name, lambda: pf.sweep(bad, progress=False))
    try:
        got = pf.sweep(scenarios, progress=False)
    except pf.SweepError as e:
        # Only mappings of fields are built here; each failure names its index.
        assert all(f"scenarios[{i}]" in str(e) for i in list(e.failures)[:5])
        return
    except (TypeError, ValueError) as e:
        assert refused_by_name(e, ["scenarios"])
        return
    assert isinstance(got, list) and len(got) == len(list(scenarios))


# Every example sweeps a mapping of cheap valid fields (run as its
# Scenario), another scenario, and the first mapping with a field made wrong
# (a SweepError for it alone, naming the field, the others run), besides the
# unconstrained fields: both branches in each passing example; the floors
# are nine tenths of the 80.
@reaches(swept=72, refused=72)
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    valid=CHEAP_MAPPINGS,
    wrong=WRONG_FIELDS,
    fields=st.dictionaries(st.sampled_from(FIELDS), field_values, max_size=3),
    cheap=st.booleans(),
)
def test_a_mapping_with_any_field_values(valid, wrong, fields, cheap):
    # An accepted mapping runs to an Episode equal to run_episode's; a refused
    # one is a SweepError that names the field, and the other scenario still
    # ran. Long scenarios are kept out by the cost model (an hour at most),
    # and `cheap` bounds the duration in half the draws.
    # (One sweep of the valid mapping, the other scenario and the wrong
    # mapping, which alone fails.)
    other = pf.Scenario(controller="eom", duration=0.04)
    assert ONE == [other]
    field, value = wrong
    with pytest.raises(pf.SweepError) as e, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unbuildable mapping's warning
        pf.sweep([valid, other, {**valid, field: value}], progress=False)
    assert list(e.value.failures) == [2] and field in e.value.failures[2], e.value.failures
    reached("refused")
    assert e.value.results[:2] == [pf.run_episode(pf.Scenario(**valid)), *ONE_EPISODES]
    reached("swept")
    if cheap:
        fields = {**fields, "duration": 0.1}
    other = pf.Scenario(controller="eom", duration=0.04)
    try:
        built = pf.Scenario(**fields)
    except (TypeError, ValueError):
        built = None
    if built is not None and built.estimated_seconds() > 2.0:
        return  # accepted, but too dear for a property test
    if built is not None and "seed" in fields and fields["seed"] is None:
        # None draws a fresh seed each time a Scenario is built: the sweep's
        # would differ from built's. The episode compared is built's.
        fields = {**fields, "seed": built.seed}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the unbuildable mapping's warning
            got = pf.sweep([fields, other], progress=False)
    except pf.SweepError as e:
        assert built is None and list(e.failures) == [0]
        assert e.results[1] == pf.run_episode(other)
        return
    assert built is not None
    assert got == [pf.run_episode(built), pf.run_episode(other)]


def check_grid(laws, seeds, width):
    axes = {
        "debris_size": [0.001 * (k + 1) for k in range(width)],
        "debris_per_metre": [float(k + 1) for k in range(width)],
    }
    try:
        points, of_law = grid.grid(laws, range(seeds), axes)
    except ValueError as e:
        unknown = any(law not in LAWS for law in laws)
        repeated = len(set(laws)) < len(laws)
        too_many = len(laws) * seeds * width * width > grid.MAX_POINTS
        assert unknown or repeated or too_many, e
        assert "law" in str(e) or "points" in str(e)
        return
    assert len(points) == len(of_law) == len(laws) * seeds * width * width
    return "made"


@st.composite
def wrong_grids(draw):
    """(laws, seeds, width) with one thing wrong: a law unknown or given
    twice, or more than a million points."""
    laws = draw(st.lists(st.sampled_from(list(LAWS)), unique=True, min_size=1, max_size=3))
    kind = draw(st.sampled_from(["unknown", "twice", "too many"]))
    if kind == "unknown":
        laws = [*laws, draw(st.sampled_from(["pf variant", "", "LQR", "x"]))]
    elif kind == "twice":
        laws = [*laws, draw(st.sampled_from(laws))]
    seeds, width = draw(st.integers(1, 20)), draw(st.integers(1, 20))
    if kind == "too many":
        seeds = grid.MAX_POINTS // (len(laws) * width * width) + 1
    return laws, seeds, width


# Every example makes a valid grid (distinct known laws, at most 20 seeds of
# 20 x 20 points) and refuses a wrong one at once, besides the unconstrained
# draw: both branches in each passing example; the floors are nine tenths
# of the 40.
@reaches(made=36, refused=36)
@settings(max_examples=40, deadline=None)
@given(
    good=st.tuples(
        st.lists(st.sampled_from(list(LAWS)), unique=True, min_size=1, max_size=3),
        st.integers(0, 20),
        st.integers(1, 20),
    ),
    bad=wrong_grids(),
    laws=st.lists(st.sampled_from([*LAWS, "pf variant", ""]), min_size=1, max_size=3),
    seeds=st.integers(min_value=0, max_value=10**7),
    width=st.integers(min_value=1, max_value=2000),
)
def test_grid_sizes_are_bounded(good, bad, laws, seeds, width):
    # Refused at once: an unknown or repeated law, or too many points; else
    # every point is made (a million at most), in bounded time.
    assert check_grid(*good) == "made"
    reached("made")
    assert check_grid(*bad) is None
    reached("refused")
    check_grid(laws, seeds, width)


class IsSet:
    """A cancel flag whose is_set returns what it is given."""

    def __init__(self, value):
        self.value = value

    def is_set(self):
        return self.value


def check_cancel(value):
    try:
        got = pf.run_episodes(ONE, cancel=value)
    except TypeError as e:
        assert "cancel" in str(e)
        return "refused"
    except InterruptedError:
        assert value.is_set() is True
        return "cancelled"
    assert value is None or value.is_set() is False
    assert got == ONE_EPISODES
    return "ran"


# Every example runs with a valid flag (None, an unset threading.Event, an
# object whose is_set returns False: the episodes), with a set one (an
# InterruptedError) and with a wrong one (no is_set, or one that returns no
# bool: a TypeError naming cancel), besides an unconstrained value: the
# three branches in each passing example; the floors are nine tenths of 40.
@reaches(ran=36, cancelled=36, refused=36)
@settings(max_examples=40, deadline=None)
@given(
    good=st.sampled_from(["None", "Event", "object"]),
    cancelled=st.sampled_from(["Event", "object"]),
    bad=st.sampled_from([3, "x", object(), IsSet(1), IsSet(None), IsSet(np.False_), IsSet("")]),
    value=anything,
)
def test_run_episodes_cancel_any_value(good, cancelled, bad, value):
    done = threading.Event()
    done.set()
    flags = {"None": None, "Event": threading.Event(), "object": IsSet(False)}
    reached(check_cancel(flags[good]))
    reached(check_cancel({"Event": done, "object": IsSet(True)}[cancelled]))
    reached(check_cancel(bad))
    s = [pf.Scenario(controller="eom", duration=0.04)]
    try:
        got = pf.run_episodes(s, cancel=value)
    except TypeError as e:
        assert "cancel" in str(e)
        return
    assert value is None
    assert got == pf.run_episodes(s)


def test_huge_sweep_is_cheap_to_refuse_or_cut():
    # A million scenarios of the cheapest kind are accepted and cut into
    # chunks without running them (the default chunk size is computed from the
    # cost model alone).
    scenarios = [pf.Scenario(controller="none", duration=0.02)] * 1_000_000
    size = chunks.default_chunk_size(scenarios, 2)
    assert 1 <= size <= len(scenarios)
    assert math.ceil(len(scenarios) / size) >= 8
