"""pf.sweep on a Dask cluster, a concurrent.futures pool and this machine (issue 12).

The cluster is a ``LocalCluster(n_workers=2, processes=True)``: two worker
processes, as two machines would be. Every check compares with
``run_episodes`` on this machine, episode for episode and bit for bit
(``Episode.__eq__`` compares every array exactly).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import pfpendulum as pf
from pfpendulum._sweep import chunks as ch
from pfpendulum._sweep import summary
from pfpendulum.cli import main

distributed = pytest.importorskip("distributed")
pd = pytest.importorskip("pandas")

FIXED = {"hinge_damping": 0.2, "track_half_length": 1e6}


def mixed() -> list[pf.Scenario]:
    """Laws that fall and laws that hold, on both plants and both layouts."""
    endless = {"plant": "world", "debris_layout": "endless", "duration": 2.0, **FIXED}
    out = []
    for seed in range(3):
        out += [
            pf.Scenario(controller="lqr", seed=seed, **endless),
            pf.Scenario(controller="pf", seed=seed, force_sign="flipped", **endless),
            pf.Scenario(plant="world", controller="pf", seed=seed, duration=2.0),
            pf.Scenario(plant="analytic", controller="eom", seed=seed, duration=2.0),
        ]
    return out


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def reference():
    scenarios = mixed()
    return scenarios, pf.run_episodes(scenarios)


# --- equality with the local run ---


@pytest.mark.parametrize("chunk_size", [None, 1, 5, 100])
def test_dask_equals_local_run(client, reference, chunk_size):
    scenarios, episodes = reference
    got = pf.sweep(scenarios, executor=client, chunk_size=chunk_size, progress=False)
    assert len(got) == len(episodes)
    assert all(a == b for a, b in zip(got, episodes, strict=True))
    assert [e.scenario for e in got] == scenarios


def test_one_worker_equals_two(reference):
    scenarios, episodes = reference
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster) as one,
    ):
        got = pf.sweep(scenarios, executor=one, chunk_size=2, progress=False)
    assert got == episodes


def test_local_and_concurrent_futures_equal_local_run(reference):
    scenarios, episodes = reference
    assert pf.sweep(scenarios, progress=False) == episodes
    assert pf.sweep(scenarios, chunk_size=1, progress=True) == episodes
    with ThreadPoolExecutor(3) as ex:
        assert pf.sweep(scenarios, executor=ex, chunk_size=2, progress=False) == episodes
    with ProcessPoolExecutor(2) as ex:
        assert pf.sweep(scenarios, executor=ex, chunk_size=4, progress=False) == episodes


class _Bar:
    """tqdm's part that sweep uses, recording into ``log``."""

    def __init__(self, log, total, **_):
        self.log, self.total, self.n = log, total, 0
        log.append(("start", total))

    def update(self, n=1):
        self.n += n
        self.log.append(("update", n))

    def close(self):
        self.log.append(("close", self.n))


class _LazyExecutor:
    """Runs a chunk when its result is asked for, and logs it: each chunk's
    results then arrive one at a time, in submission order."""

    def __init__(self, log):
        self.log = log

    def submit(self, fn, *args):
        log = self.log

        class Lazy:
            def result(self):
                log.append(("chunk", len(args[0])))
                return fn(*args)

            def cancel(self):
                return False

        return Lazy()


def test_progress_bar_counts_every_chunk(reference, capsys, monkeypatch):
    """The bar's total is the number of chunks, and it moves by one as each
    chunk's results arrive, before the next chunk is waited for."""
    scenarios, episodes = reference
    log: list = []
    monkeypatch.setattr("tqdm.tqdm", lambda **kw: _Bar(log, **kw))
    got = pf.sweep(scenarios, executor=_LazyExecutor(log), chunk_size=5, progress=True)
    assert got == episodes
    # 12 scenarios in chunks of 5: 5, 5 and 2.
    assert log == [
        ("start", 3),
        ("chunk", 5),
        ("update", 1),
        ("chunk", 5),
        ("update", 1),
        ("chunk", 2),
        ("update", 1),
        ("close", 3),
    ]
    monkeypatch.undo()
    # The real bar, on stderr, ends at 3 of 3 chunks.
    assert pf.sweep(scenarios, chunk_size=5, progress=True) == episodes
    counts = re.findall(r"(\d+)/(\d+) \[", capsys.readouterr().err)
    assert counts[0] == ("0", "3") and counts[-1] == ("3", "3")


def test_mappings_are_built_like_scenarios(reference):
    scenarios, episodes = reference
    got = pf.sweep([s.to_dict() for s in scenarios], chunk_size=3, progress=False)
    assert got == episodes


def test_empty_sweep():
    assert pf.sweep([], progress=False) == []
    frame = pf.sweep([], summary=True, progress=False)
    assert list(frame.columns) == [*pf.Scenario.fields(), *pf.SUMMARY_COLUMNS]
    assert len(frame) == 0


# --- a dead worker ---


def test_worker_killed_mid_sweep_loses_nothing(client):
    # Long enough that the kill lands while chunks are running: 16 chunks of
    # one 4 s LQR episode on the endless field (about 0.1-0.3 s each).
    scenarios = [
        pf.Scenario(
            plant="world", debris_layout="endless", controller="lqr", seed=s, duration=4.0, **FIXED
        )
        for s in range(16)
    ]
    expected = pf.run_episodes(scenarios)
    client.wait_for_workers(2)
    pids = client.run(os.getpid)
    result: dict[str, object] = {}

    def go():
        try:
            result["episodes"] = pf.sweep(scenarios, executor=client, chunk_size=1, progress=False)
        except BaseException as e:  # reported below
            result["error"] = e

    thread = threading.Thread(target=go)
    thread.start()
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline and thread.is_alive():
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        victim = busy[0] if busy else None
        time.sleep(0.01)
    assert victim is not None, "no chunk was seen running"
    os.kill(pids[victim], signal.SIGKILL)
    killed_while_running = thread.is_alive()
    thread.join(120)
    assert not thread.is_alive()
    assert killed_while_running
    assert "error" not in result, result.get("error")
    assert result["episodes"] == expected
    # The worker did die: its process is gone (the nanny starts a new one).
    client.wait_for_workers(2, timeout=60)
    assert pids[victim] not in client.run(os.getpid).values()


# --- a failing scenario ---


def test_failing_scenario_is_named_and_the_others_kept(client, reference):
    scenarios, episodes = reference
    items: list[object] = [s.to_dict() for s in scenarios]
    bad = {**scenarios[5].to_dict(), "debris_size": -0.01}
    items.insert(5, bad)
    with pytest.warns(UserWarning, match=r"scenarios\[5\]"), pytest.raises(pf.SweepError) as info:
        pf.sweep(items, executor=client, chunk_size=2, progress=False)
    err = info.value
    assert isinstance(err, ValueError)
    assert list(err.failures) == [5]
    assert "debris_size" in err.failures[5] and "-0.01" in err.failures[5]
    assert "scenarios[5]" in str(err)
    assert err.results[5] is None
    assert err.results[:5] + err.results[6:] == episodes


def test_failing_scenario_in_a_summary(client, reference):
    scenarios, _ = reference
    items: list[object] = list(scenarios[:4])
    items.append({"plant": "world", "pf_observation_std": math.nan})
    with pytest.warns(UserWarning), pytest.raises(pf.SweepError) as info:
        pf.sweep(items, executor=client, summary=True, progress=False)
    assert list(info.value.failures) == [4]
    assert "pf_observation_std" in info.value.failures[4]
    frame = info.value.results
    assert list(frame.index) == [0, 1, 2, 3]


def test_a_runtime_failure_fails_alone(monkeypatch):
    # A scenario that passes its checks but fails in the core (a recording
    # that cannot be allocated, say) cannot be made on purpose: the core's
    # ValueError is injected for one seed, and the chunk must isolate it.
    scenarios = [pf.Scenario(controller="eom", seed=s, duration=0.5) for s in range(4)]
    real = ch.run_episodes

    def flaky(batch, threads=None, cancel=None):
        if any(s.seed == 2 for s in batch):
            if len(batch) == 1:
                raise ValueError("scenarios[0]: duration: cannot be allocated")
            raise ValueError("scenarios[2]: duration: cannot be allocated")
        return real(batch, threads=threads, cancel=cancel)

    monkeypatch.setattr(ch, "run_episodes", flaky)
    with pytest.raises(pf.SweepError) as info:
        pf.sweep(scenarios, chunk_size=4, progress=False)
    assert list(info.value.failures) == [2]
    assert "cannot be allocated" in info.value.failures[2]
    expected = real(scenarios)
    assert [info.value.results[i] for i in (0, 1, 3)] == [expected[i] for i in (0, 1, 3)]


class _LosingExecutor:
    """Runs chunks at once, but loses the second one (a KilledWorker, say)."""

    def __init__(self):
        self.calls = 0

    def submit(self, fn, *args):
        self.calls += 1
        f: Future = Future()
        if self.calls == 2:
            f.set_exception(RuntimeError("worker lost"))
        else:
            f.set_result(fn(*args))
        return f


def test_a_lost_chunk_fails_its_scenarios_and_keeps_the_rest():
    scenarios = [pf.Scenario(controller="eom", seed=s, duration=0.5) for s in range(6)]
    with pytest.raises(pf.SweepError) as info:
        pf.sweep(scenarios, executor=_LosingExecutor(), chunk_size=2, progress=False)
    failed = sorted(info.value.failures)
    assert len(failed) == 2
    assert all("worker lost" in m for m in info.value.failures.values())
    expected = pf.run_episodes(scenarios)
    for i in range(6):
        if i not in failed:
            assert info.value.results[i] == expected[i]


# --- summaries ---


def test_summary_rows(client, reference):
    scenarios, episodes = reference
    frame = pf.sweep(scenarios, executor=client, summary=True, chunk_size=3, progress=False)
    assert list(frame.columns) == [*pf.Scenario.fields(), *pf.SUMMARY_COLUMNS]
    assert list(frame.index) == list(range(len(scenarios)))
    assert frame.equals(pf.sweep(scenarios, summary=True, progress=False))
    for i, (s, e) in enumerate(zip(scenarios, episodes, strict=True)):
        row = frame.loc[i]
        back = {f: (None if row[f] is pd.NA else row[f]) for f in pf.Scenario.fields()}
        assert pf.Scenario.from_dict(back) == s
        assert row["survived"] == (e.end_reason == "duration")
        assert row["end_reason"] == e.end_reason
        assert row["end_time"] == e.time[-1]
        if e.fall_time is None:
            assert row["fall_time"] is pd.NA
        else:
            assert row["fall_time"] == e.fall_time
        assert row["rms_angle"] == pytest.approx(np.sqrt(np.mean(e.angle**2)), rel=1e-12)
        assert row["distance_travelled"] == e.distance_travelled
        rises = np.maximum(np.diff(e.debris_contacts.astype(np.int64)), 0).sum()
        assert row["contacts"] == rises + e.debris_contacts[0]
        if s.controller == "pf":
            err = np.abs(e.angle_estimate - np.abs(e.angle))
            assert row["mean_estimation_error"] == pytest.approx(np.nanmean(err), rel=1e-12)
        else:
            assert row["mean_estimation_error"] is pd.NA
    # Something happened in these rows: falls and survivals, contacts, travel.
    assert frame["survived"].any() and not frame["survived"].all()
    assert (frame["contacts"] > 0).any()
    assert (frame["distance_travelled"] > 0).all()


def test_summary_of_a_non_finite_end_has_no_nan():
    # No validated scenario reaches a non-finite state (the laws' forces are
    # bounded), so the reduction is checked on a real episode whose last row
    # is made what the core records at a non_finite end: NaN state and force.
    from types import SimpleNamespace

    e = pf.run_episode(pf.Scenario(plant="world", controller="pf", seed=1, duration=1.0))
    arrays = {k: np.array(v) for k, v in e.to_dict().items() if isinstance(v, np.ndarray)}
    for f in ("cart_position", "cart_velocity", "angle", "angular_velocity"):
        arrays[f][-1] = np.nan
    broken = SimpleNamespace(
        **arrays,
        scenario=e.scenario,
        end_reason="non_finite",
        fall_time=None,
        distance_travelled=math.nan,
        max_speed=math.inf,
    )
    frame = summary.summary_frame({0: summary.summary_row(broken)})
    row = frame.loc[0]
    assert row["end_reason"] == "non_finite" and not row["survived"]
    for name in ("fall_time", "rms_angle", "distance_travelled", "max_speed"):
        assert row[name] is pd.NA, name
    assert math.isfinite(row["mean_estimation_error"])
    values = frame[list(pf.SUMMARY_COLUMNS[2:])].to_numpy().ravel().tolist()
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in values)


def test_summary_optional_fields_are_na_and_round_trip(tmp_path):
    scenarios = [
        pf.Scenario(controller="eom", duration=0.2, seed=1),
        pf.Scenario(controller="eom", duration=0.2, seed=2**64 - 1, force_limit=15.0),
        pf.Scenario(
            plant="world",
            controller="lqr",
            duration=0.2,
            solver_iterations=8,
            ground_friction=0.5,
            **FIXED,
        ),
    ]
    frame = pf.sweep(scenarios, summary=True, progress=False)
    assert frame["force_limit"].dtype == "Float64" and frame["force_limit"][0] is pd.NA
    assert frame["solver_iterations"].dtype == "Int64" and frame["solver_iterations"][2] == 8
    assert frame["seed"][1] == 2**64 - 1
    for i, s in enumerate(scenarios):
        row = frame.loc[i]
        back = {f: (None if row[f] is pd.NA else row[f]) for f in pf.Scenario.fields()}
        assert pf.Scenario.from_dict(back) == s
    # Through Parquet and back: the same frame, the tuple fields as their text.
    from pfpendulum._sweep.grid import write_table

    frame.insert(0, "law", "x")
    path = write_table(frame, tmp_path)
    read = pd.read_parquet(path)
    assert read["pf_angle_range"][0] == repr(scenarios[0].pf_angle_range)
    assert read["force_limit"][0] is pd.NA and read["force_limit"][1] == 15.0
    assert read["seed"].tolist() == frame["seed"].tolist()


def test_sweep_error_pickles():
    import pickle

    err = pf.SweepError({3: "boom"}, [None, 1], 4)
    back = pickle.loads(pickle.dumps(err))
    assert back.failures == {3: "boom"} and back.results == [None, 1] and str(back) == str(err)


def test_cut_by_cost_balances_and_keeps_every_scenario():
    costs = [10.0] * 125 + [0.1] * 875
    order = sorted(range(1000), key=lambda i: -costs[i])
    chunks = ch.cut_by_cost(order, costs, 8)
    assert [i for c in chunks for i in c] == order
    assert len(chunks) <= 8
    totals = [sum(costs[i] for i in c) for c in chunks]
    # Each chunk within one dear scenario's cost of the equal share (1337.5 / 8).
    assert len(chunks) == 8
    assert all(abs(t - sum(costs) / 8) <= 10.0 for t in totals), totals
    # Few scenarios for many chunks: one each.
    assert ch.cut_by_cost([2, 0, 1], [1.0, 1.0, 1.0], 8) == [[2], [0], [1]]


# --- threads and processes ---


def test_worker_threads_where_a_chunk_runs(client):
    pid = os.getpid()
    assert ch._worker_threads(pid) is None  # this process: rayon's pool over every core
    assert set(client.run(ch._worker_threads, pid).values()) == {1}  # a Dask worker's nthreads
    with ProcessPoolExecutor(1) as ex:
        assert ex.submit(ch._worker_threads, pid).result() == 1


def test_a_forked_process_pool_after_a_threaded_batch_does_not_hang():
    # Regression: a child forked after run_episodes(threads=1) inherited the
    # parent's cached Rust pool without its threads, and waited forever.
    code = textwrap.dedent(
        """
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        import pfpendulum as pf
        s = [pf.Scenario(controller="eom", duration=0.1, seed=i) for i in range(4)]
        ref = pf.run_episodes(s, threads=1)
        with ProcessPoolExecutor(2, mp_context=mp.get_context("fork")) as ex:
            got = pf.sweep(s, executor=ex, chunk_size=2, progress=False)
        print("same" if got == ref else "different")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "same", out.stderr


def test_a_client_without_workers_warns_about_the_default_chunk_size():
    with (
        distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster,
        distributed.Client(cluster) as empty,
        pytest.warns(UserWarning, match="no workers"),
    ):
        assert ch.worker_threads_of(empty) == ch.cores()


# --- the command line ---


def _report(path):
    text = (path / "report.md").read_text(encoding="utf-8")
    return re.sub(r"run took \d+ s", "run took N s", text)


def test_reproduce_scheduler_local_gives_the_same_report(tmp_path):
    args = ["reproduce", "--quick", "--seeds", "1", "--side-seeds", "1"]
    assert main([*args, "--out", str(tmp_path / "here")]) == 0
    assert main([*args, "--scheduler", "local", "--out", str(tmp_path / "dask")]) == 0
    assert _report(tmp_path / "here") == _report(tmp_path / "dask")
    assert "run took N s" in _report(tmp_path / "here")


def test_reproduce_scheduler_errors(tmp_path, capsys):
    assert (
        main(
            [
                "reproduce",
                "--quick",
                "--scheduler",
                "local",
                "--threads",
                "2",
                "--out",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "--threads" in capsys.readouterr().err
    assert (
        main(["reproduce", "--quick", "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path)])
        == 2
    )
    assert "scheduler" in capsys.readouterr().err


GRID = [
    "--law",
    "pf",
    "lqr",
    "--seeds",
    "2",
    "--duration",
    "1.0",
    "--debris-size",
    "0.005",
    "0.01",
    "--no-progress",
]


def test_sweep_command_writes_table_and_figures(tmp_path, capsys):
    assert main(["sweep", *GRID, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "pf" in out and "lqr" in out
    frame = pd.read_parquet(tmp_path / "a" / "sweep.parquet")
    assert len(frame) == 2 * 2 * 2
    assert set(frame["law"]) == {"pf", "lqr"}
    assert sorted(set(frame["debris_size"])) == [0.005, 0.01]
    assert set(frame["debris_layout"]) == {"endless"}
    assert (tmp_path / "a" / "survival_by_debris_size.png").stat().st_size > 0
    # The same grid on a LocalCluster: the same table.
    assert (
        main(
            [
                "sweep",
                *GRID,
                "--scheduler",
                "local",
                "--chunk-size",
                "3",
                "--out",
                str(tmp_path / "b"),
            ]
        )
        == 0
    )
    other = pd.read_parquet(tmp_path / "b" / "sweep.parquet")
    assert frame.equals(other)


def test_sweep_command_connects_to_a_scheduler_address(client, tmp_path, capsys):
    # --scheduler ADDRESS: the running cluster's scheduler, left running after.
    address = client.scheduler.address
    assert main(["sweep", *GRID, "--scheduler", address, "--out", str(tmp_path)]) == 0
    frame = pd.read_parquet(tmp_path / "sweep.parquet")
    assert len(frame) == 8
    assert client.run(os.getpid)  # the workers are still there


def test_sweep_command_writes_csv_without_pyarrow(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert main(["sweep", *GRID, "--law", "lqr", "--out", str(tmp_path)]) == 0
    frame = pd.read_csv(tmp_path / "sweep.csv", index_col="index")
    assert len(frame) == 4 and set(frame["law"]) == {"lqr"}
    assert not (tmp_path / "sweep.parquet").exists()


def test_sweep_command_names_a_bad_grid_point(tmp_path, capsys):
    assert main(["sweep", *GRID, "--debris-size", "0.01", "-1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "grid point" in err and "debris_size" in err


def test_sweep_command_rejects_repeats_and_a_controller(tmp_path, capsys):
    assert main(["sweep", *GRID, "--debris-size", "0.01", "0.01", "--out", str(tmp_path)]) == 2
    assert "given twice" in capsys.readouterr().err
    assert main(["sweep", *GRID, "--controller", "eom", "--out", str(tmp_path)]) == 2
    assert "controller" in capsys.readouterr().err


def test_sweep_figures_sort_numbers_and_show_none(tmp_path, capsys):
    args = [
        "sweep",
        "--plant",
        "analytic",
        "--law",
        "lqr",
        "--seeds",
        "1",
        "--duration",
        "0.1",
        "--debris-size",
        "0.02",
        "0.005",
        "--force-limit",
        "None",
        "10.0",
        "--no-progress",
    ]
    assert main([*args, "--out", str(tmp_path)]) == 0
    for name in ("survival_by_debris_size.png", "survival_by_force_limit.png"):
        assert (tmp_path / name).stat().st_size > 0
    frame = pd.read_parquet(tmp_path / "sweep.parquet")
    assert frame["force_limit"].isna().sum() == 2


def test_a_grid_with_failures_writes_the_rest(tmp_path):
    from pfpendulum._sweep.grid import GridError, run_grid

    axes = {"plant": ["analytic"], "duration": [0.2], "debris_size": [0.005, 0.01, 0.02]}
    with pytest.raises(GridError) as info:
        run_grid(
            ["eom"],
            range(2),
            axes,
            tmp_path,
            executor=_LosingExecutor(),
            chunk_size=2,
            progress=False,
        )
    err = info.value
    names = sorted(p.name for p in err.paths)
    assert names == ["survival_by_debris_size.png", "sweep.parquet", "sweep_failures.csv"]
    failures = pd.read_csv(tmp_path / "sweep_failures.csv", index_col="index")
    table = pd.read_parquet(tmp_path / "sweep.parquet")
    assert len(failures) == 2 and len(table) == 4
    assert sorted([*failures.index, *table.index]) == list(range(6))
    assert failures["error"].str.contains("worker lost").all()
