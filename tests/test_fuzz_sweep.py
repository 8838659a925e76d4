"""Property-based tests of pf.sweep, its grid (pfpendulum sweep) and
run_episodes' cancel: every argument, of any type or value, is accepted or
refused by name (TypeError/ValueError, never a PanicException), and an
accepted sweep returns what run_episodes does, in bounded time."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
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


@settings(max_examples=60, deadline=None)
@given(chunk_size=anything)
def test_chunk_size_any_value(chunk_size):
    s = [pf.Scenario(controller="eom", duration=0.04, seed=i) for i in range(3)]
    try:
        got = pf.sweep(s, chunk_size=chunk_size, progress=False)
    except (TypeError, ValueError) as e:
        assert refused_by_name(e, ["chunk_size"])
        return
    assert chunk_size is None or (
        isinstance(chunk_size, int | np.integer)
        and not isinstance(chunk_size, bool)
        and 1 <= chunk_size <= chunks.MAX_CHUNK_SIZE
    )
    assert got == pf.run_episodes(s)


@settings(max_examples=60, deadline=None)
@given(executor=anything, summary=anything, progress=anything, threads=anything)
def test_other_arguments_any_value(executor, summary, progress, threads):
    s = [pf.Scenario(controller="eom", duration=0.04)]
    try:
        pf.sweep(s, executor=executor, summary=summary, progress=progress, threads=threads)
    except (TypeError, ValueError) as e:
        assert refused_by_name(e, ["executor", "summary", "progress", "threads"])
        return
    assert executor is None
    assert isinstance(summary, bool) and isinstance(progress, bool)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios=anything | st.lists(anything, max_size=4))
def test_scenarios_any_value(scenarios):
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


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    fields=st.dictionaries(st.sampled_from(FIELDS), field_values, max_size=3),
    cheap=st.booleans(),
)
def test_a_mapping_with_any_field_values(fields, cheap):
    # An accepted mapping runs to an Episode equal to run_episode's; a refused
    # one is a SweepError that names the field, and the other scenario still
    # ran. Long scenarios are kept out by the cost model (an hour at most),
    # and `cheap` bounds the duration in half the draws.
    if cheap:
        fields = {**fields, "duration": 0.1}
    other = pf.Scenario(controller="eom", duration=0.04)
    try:
        built = pf.Scenario(**fields)
    except (TypeError, ValueError):
        built = None
    if built is not None and built.estimated_seconds() > 2.0:
        return  # accepted, but too dear for a property test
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


@settings(max_examples=40, deadline=None)
@given(
    laws=st.lists(st.sampled_from([*LAWS, "pf variant", ""]), min_size=1, max_size=3),
    seeds=st.integers(min_value=0, max_value=10**7),
    width=st.integers(min_value=1, max_value=2000),
)
def test_grid_sizes_are_bounded(laws, seeds, width):
    # Refused at once: an unknown or repeated law, or too many points; else
    # every point is made (a million at most), in bounded time.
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


@settings(max_examples=40, deadline=None)
@given(value=anything)
def test_run_episodes_cancel_any_value(value):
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
