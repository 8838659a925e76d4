"""Counted branches of the property tests (issue 21): a fuzz test must show
that its success branch ran, not only that nothing failed.

    @reaches(success=20, refused=10)  # floors, with the reasoning in a comment
    @settings(max_examples=60)
    @given(...)
    def test_x(...):
        ...
        reached("success")

``@reaches`` goes outside ``@given`` and ``@settings``. It counts the
examples Hypothesis actually runs (generated ones, and any replayed from the
example database, by wrapping ``test.hypothesis.inner_test``) and every
``reached(branch)`` call in them; each call is also a Hypothesis ``event``,
so ``--hypothesis-show-statistics`` lists the share of examples per branch.
When the Hypothesis run passed, every branch named in the decorator must
have been reached at least its floor's number of times, or the test fails
with the counts. (A failing run fails on its own error: its counts, taken
while shrinking, mean nothing.) Without the generate phase
(``--hypothesis-phases`` leaving it out) too few examples run for any
floor, and none is checked.

The counts are per process, so pytest-xdist's workers keep their own; a test
runs in one worker. ``pytest -s`` prints each test's counts, and with
``PFPENDULUM_REACH_LOG=path`` every test appends them to ``path`` as a JSON
line (which works under xdist too, where -s shows nothing).
"""

from __future__ import annotations

import functools
import json
import os
from collections import Counter

from hypothesis import Phase, event

# The @reaches test running now: its counts, and the branches the current
# example has reached so far.
_running: list[tuple[Counter, set[str]]] = []


def reached(branch: str) -> None:
    """Count the running example as having reached ``branch`` (once per
    example, however often it is called)."""
    if not _running:
        raise RuntimeError("reached() called outside a test decorated with @reaches")
    counts, seen = _running[-1]
    if branch not in seen:
        seen.add(branch)
        counts[branch] += 1
        event(branch)


def reaches(**floors: int):
    """Fail the decorated Hypothesis test unless each branch was reached at
    least ``floors[branch]`` times over the examples it ran."""

    def decorate(test):
        handle = getattr(test, "hypothesis", None)
        if handle is None:
            raise TypeError("@reaches goes outside @given (above it)")
        inner = handle.inner_test

        @functools.wraps(inner)
        def counted(*args, **kwargs):
            if _running:
                counts, seen = _running[-1]
                counts["examples"] += 1
                seen.clear()
            return inner(*args, **kwargs)

        handle.inner_test = counted

        @functools.wraps(test)
        def run(*args, **kwargs):
            __tracebackhide__ = True
            # pytest's hypothesis plugin may give this wrapper new settings.
            test._hypothesis_internal_use_settings = run._hypothesis_internal_use_settings
            counts: Counter = Counter()
            _running.append((counts, set()))
            try:
                test(*args, **kwargs)
            finally:
                _running.pop()
            report = ", ".join(f"{b} {counts[b]} (floor {f})" for b, f in floors.items()) + "".join(
                f", {b} {n}" for b, n in counts.items() if b not in (*floors, "examples")
            )
            line = f"{test.__name__}: {counts['examples']} examples: {report}"
            print(line)
            path = os.environ.get("PFPENDULUM_REACH_LOG")
            if path:
                with open(path, "a") as f:
                    entry = {"test": test.__name__, "floors": floors, "counts": dict(counts)}
                    f.write(json.dumps(entry) + "\n")
            if Phase.generate not in run._hypothesis_internal_use_settings.phases:
                return
            low = [b for b, f in floors.items() if counts[b] < f]
            assert not low, f"branch {', '.join(low)} reached too rarely: {line}"

        run.reach_floors = floors
        return run

    return decorate
