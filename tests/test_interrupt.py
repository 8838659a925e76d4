"""Ctrl-C reaches a long run: run_episode, run_episodes and a local sweep stop
soon after SIGINT and raise KeyboardInterrupt, instead of running to the end;
run_episodes' cancel stops a batch running on another thread."""

import signal
import subprocess
import sys
import textwrap

import pytest

# The LQR holds the pole, so this runs its 10^6 control steps of 1000 RK4
# substeps each: minutes of work, within the cost model's cap, so the only way
# to end within the test's time is Ctrl-C.
LONG = "pf.Scenario(plant='analytic', controller='lqr', substeps=1000, duration=20_000.0)"


@pytest.mark.parametrize(
    "call",
    [
        f"pf.run_episode({LONG})",
        f"pf.run_episodes([{LONG}, {LONG}], threads=2)",
        # The local sweep's chunks run in a thread pool, out of the signal's
        # reach: the interrupted main thread cancels them (run_episodes' cancel).
        f"pf.sweep([{LONG}, {LONG}, {LONG}], chunk_size=1, progress=False)",
    ],
    ids=["run_episode", "run_episodes", "sweep"],
)
def test_ctrl_c_interrupts_a_long_run(call):
    code = textwrap.dedent(
        f"""
        import sys
        import pfpendulum as pf
        print("start", flush=True)
        try:
            {call}
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(0)
        print("finished", flush=True)
        """
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert child.stdout.readline().strip() == "start"
    # Let the run get going, then press Ctrl-C.
    try:
        child.communicate(timeout=2)
    except subprocess.TimeoutExpired:
        pass
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120)
    assert "interrupted" in out, out + err
    assert "finished" not in out


def test_cancel_stops_a_batch_on_another_thread():
    import threading
    import time

    import pfpendulum as pf

    long = pf.Scenario(plant="analytic", controller="lqr", substeps=1000, duration=20_000.0)
    cancel = threading.Event()
    caught: list[BaseException] = []

    def run():
        try:
            pf.run_episodes([long, long], threads=2, cancel=cancel)
        except BaseException as e:
            caught.append(e)

    thread = threading.Thread(target=run)
    thread.start()
    time.sleep(0.5)
    assert thread.is_alive()
    cancel.set()
    thread.join(60)
    assert not thread.is_alive()
    assert len(caught) == 1 and isinstance(caught[0], InterruptedError)
    assert "cancel" in str(caught[0])


def test_cancel_argument_is_checked():
    import threading

    import pfpendulum as pf

    s = [pf.Scenario(controller="eom", duration=0.1)]
    assert len(pf.run_episodes(s, cancel=threading.Event())) == 1
    done = threading.Event()
    done.set()
    with pytest.raises(InterruptedError):
        pf.run_episodes(s, cancel=done)
    with pytest.raises(TypeError, match="cancel"):
        pf.run_episodes(s, cancel=3)

    class Odd:
        def is_set(self):
            return "yes"

    with pytest.raises(TypeError, match="cancel"):
        pf.run_episodes(s, cancel=Odd())

    class Raising:
        def is_set(self):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        pf.run_episodes(s, cancel=Raising())
