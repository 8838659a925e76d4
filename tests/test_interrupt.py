"""Ctrl-C reaches a long run: run_episode and run_episodes stop soon after
SIGINT and raise KeyboardInterrupt, instead of running to the end."""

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
    [f"pf.run_episode({LONG})", f"pf.run_episodes([{LONG}, {LONG}], threads=2)"],
    ids=["run_episode", "run_episodes"],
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
