"""tests/_reach.py, the counted branches of the property tests: every
Hypothesis test in tests/ states its floors, and a floor not reached fails."""

import importlib
import pathlib

import pytest
from _reach import reached, reaches
from hypothesis import Phase, example, given, settings
from hypothesis import strategies as st

TESTS = pathlib.Path(__file__).parent


def property_tests():
    for path in sorted(TESTS.glob("test_*.py")):
        module = importlib.import_module(path.stem)
        for name, obj in vars(module).items():
            if name.startswith("test_") and getattr(obj, "is_hypothesis_test", False):
                yield f"{path.name}::{name}", obj


def test_every_property_test_states_the_floors_of_its_branches():
    """Issue 21: every fuzz test counts how often it ran its success branch
    and fails below a floor it states, so each is decorated with @reaches."""
    found = dict(property_tests())
    assert len(found) >= 25, sorted(found)
    bare = [name for name, test in found.items() if not getattr(test, "reach_floors", None)]
    assert not bare, f"property tests without @reaches(...) floors: {bare}"


def test_a_floor_not_reached_fails_with_the_counts():
    @reaches(even=40)
    @settings(max_examples=50, database=None)
    @given(st.integers(0, 9))  # ten values: Hypothesis stops after about ten examples
    def few(x):
        if x % 2 == 0:
            reached("even")

    with pytest.raises(AssertionError, match=r"branch even reached too rarely: few: \d+ examples"):
        few()


def test_a_branch_counts_once_an_example_and_the_examples_are_those_run():
    seen = []

    @reaches(twice=1)
    @settings(max_examples=30, database=None)
    @given(st.integers())
    def counted(x):
        seen.append(x)
        reached("twice")
        reached("twice")

    counted()
    assert counted.reach_floors == {"twice": 1}
    # The floor is met; now ask for one more example than were run.
    runs = len(seen)

    @reaches(twice=runs + 1)
    @settings(max_examples=runs, database=None)
    @given(st.integers())
    def one_short(x):
        reached("twice")
        reached("twice")

    with pytest.raises(AssertionError, match=rf"twice {runs} \(floor {runs + 1}\)"):
        one_short()


def test_a_failing_run_fails_on_its_own_error_not_on_a_floor():
    @reaches(ran=1000)
    @settings(max_examples=20, database=None, phases=[Phase.generate, Phase.shrink])
    @given(st.integers(0, 100))
    def fails(x):
        reached("ran")
        assert x < 50, "its own error"

    with pytest.raises(AssertionError, match="its own error"):
        fails()


def test_no_floor_is_checked_without_the_generate_phase():
    runs = []

    @reaches(ran=1000)
    @settings(database=None, phases=[Phase.explicit])
    @given(st.integers())
    @example(7)
    def explicit_only(x):
        runs.append(x)
        reached("ran")

    explicit_only()
    assert runs == [7]


def test_reached_outside_a_counted_test_is_an_error():
    with pytest.raises(RuntimeError, match="outside a test decorated with @reaches"):
        reached("anything")
