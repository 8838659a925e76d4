"""pf.sweep on a Dask LocalCluster: one worker against two, the chunk size, the
per-task overhead (issue 12).

    python benches/sweep.py            # full run (about five minutes)
    python benches/sweep.py --quick    # fewer rounds

Workload: 64 world episodes of 10 s on the endless field of 5 mm pieces at
11 a metre: 32 under the LQR baseline (which holds the pole the whole 10 s)
and 32 under the pf variant (which mostly falls within 10 s), so the chunks'
costs differ as a real sweep's do. The peer is ``run_episodes`` on this
machine (one thread, and every core) in the same process.

The scaling is timed in rounds of four: Dask with 1 worker and with 2, and
``run_episodes`` on one thread and on two (what the machine's two cores give
at best), the order rotating; a ratio is the median of the per-round ratios:
both sides of a round saw about the same load of this shared, noisy machine.
The chunk sizes are timed in rounds that run each once, the order rotating.
The clusters are started once, outside the timings: their start-up is
reported apart.

The per-task overhead is measured with 256 chunks of one analytic episode of
one step each (their own work is microseconds): the time per chunk on one
worker, less the same episodes run locally, is what a chunk costs beyond its
episodes (submit, schedule, pickle both ways, fetch the result).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import pfpendulum as pf
from pfpendulum._sweep.chunks import default_chunk_size

FIXED = {"hinge_damping": 0.2, "track_half_length": 1e6}
PF_VARIANT = {"force_sign": "flipped", **FIXED}


def workload() -> list[pf.Scenario]:
    common = {
        "plant": "world",
        "debris_layout": "endless",
        "debris_size": 0.005,
        "debris_per_metre": 11.0,
        "duration": 10.0,
    }
    lqr = [pf.Scenario(controller="lqr", seed=s, **common, **FIXED) for s in range(32)]
    pfv = [pf.Scenario(controller="pf", seed=s, **common, **PF_VARIANT) for s in range(32)]
    return lqr + pfv


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 rounds of each, not 7 and 5")
    args = parser.parse_args()
    rounds = 3 if args.quick else 5

    from distributed import Client, LocalCluster

    scenarios = workload()
    reference = pf.run_episodes(scenarios)
    steps = sum(len(e) for e in reference)
    survived = sum(e.end_reason == "duration" for e in reference)
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, pfpendulum {pf.__version__}"
    )
    print(
        f"workload: {len(scenarios)} world episodes of 10 s ({survived} ran the 10 s; "
        f"{steps} control steps)"
    )

    start = time.perf_counter()
    one = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0")
    c1 = Client(one)
    two = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    c2 = Client(two)
    print(f"two clusters started in {time.perf_counter() - start:.1f} s")
    # Warm both (imports on the workers), and check the results once.
    assert pf.sweep(scenarios, executor=c1, progress=False) == reference
    assert pf.sweep(scenarios, executor=c2, progress=False) == reference

    default = default_chunk_size(scenarios, 2)

    scaling = {
        "sweep, Dask 1 worker": lambda: pf.sweep(scenarios, executor=c1, progress=False),
        "sweep, Dask 2 workers": lambda: pf.sweep(scenarios, executor=c2, progress=False),
        "run_episodes, 1 thread": lambda: pf.run_episodes(scenarios, threads=1),
        "run_episodes, 2 threads": lambda: pf.run_episodes(scenarios, threads=2),
    }
    n_rounds = 3 if args.quick else 7
    st = {n: [] for n in scaling}
    keys = list(scaling)
    for r in range(n_rounds):
        for n in keys[r % 4 :] + keys[: r % 4]:
            st[n].append(timed(scaling[n]))
    med = statistics.median

    def ratios(a: str, b: str) -> list[float]:
        return [x / y for x, y in zip(st[a], st[b], strict=True)]

    print(f"\n{n_rounds} rounds of the four, the order rotating; medians (s)")
    for n in keys:
        extra = f"   (default chunk_size {default})" if n == "sweep, Dask 2 workers" else ""
        print(f"  {n:28s} {med(st[n]):6.2f}{extra}")
    for label, a, b in (
        ("2 workers against 1 (the bar is 1.6x)", "sweep, Dask 1 worker", "sweep, Dask 2 workers"),
        (
            "the ceiling: run_episodes 2 threads against 1",
            "run_episodes, 1 thread",
            "run_episodes, 2 threads",
        ),
        (
            "Dask 1 worker against run_episodes 1 thread",
            "run_episodes, 1 thread",
            "sweep, Dask 1 worker",
        ),
        (
            "Dask 2 workers against run_episodes 2 threads",
            "run_episodes, 2 threads",
            "sweep, Dask 2 workers",
        ),
    ):
        r = ratios(a, b)
        print(f"  {label:48s} {med(r):.2f}x (rounds: {min(r):.2f}-{max(r):.2f})")

    contenders = {
        "run_episodes, 2 threads": lambda: pf.run_episodes(scenarios, threads=2),
        "sweep, local (executor=None)": lambda: pf.sweep(scenarios, progress=False),
        "sweep, Dask 2 workers, default (equal cost)": lambda: pf.sweep(
            scenarios, executor=c2, progress=False
        ),
    }
    for size in (1, 4, 8, 16, 32, 64):
        contenders[f"sweep, Dask 2 workers, chunk_size={size}"] = lambda size=size: pf.sweep(
            scenarios, executor=c2, chunk_size=size, progress=False
        )
    names = list(contenders)
    times: dict[str, list[float]] = {n: [] for n in names}
    for r in range(rounds):
        order = names[r % len(names) :] + names[: r % len(names)]
        for n in order:
            times[n].append(timed(contenders[n]))
    print(f"\nchunk sizes: medians of {rounds} rounds (s), the order rotating")
    for n in names:
        print(f"  {n:44s} {statistics.median(times[n]):7.2f}")

    tiny = [pf.Scenario(controller="eom", seed=s, duration=0.02) for s in range(256)]
    over = []
    for _ in range(rounds):
        local = timed(lambda: pf.run_episodes(tiny, threads=1))
        dask = timed(lambda: pf.sweep(tiny, executor=c1, chunk_size=1, progress=False))
        over.append((dask - local) / len(tiny))
    print(
        f"\nper-task overhead, one worker, 256 chunks of one one-step episode: "
        f"{statistics.median(over) * 1e3:.2f} ms a chunk (median of {rounds})"
    )
    for c, cl in ((c1, one), (c2, two)):
        c.close()
        cl.close()


if __name__ == "__main__":
    main()
