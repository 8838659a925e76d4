"""Environment steps per second: pfpendulum's environments against named peers,
in one process, interleaved.

    python benches/compare_env.py            # full run (about two minutes)
    python benches/compare_env.py --quick    # shorter samples, fewer rounds

Contenders (random actions drawn up front; every env resets at its episodes'
ends, the vector envs by their own autoreset):

- gymnasium's CartPole-v1, one env, and a SyncVectorEnv of N = 64;
- envpool's CartPole-v1 at N = 64 (C++; skipped if ``import envpool`` fails);
- ours: ``DebrisCartPoleDiscrete-v0`` on the analytic plant, one env and the
  Rust-batched vector env at N = 64 (all cores, and one thread), and on the
  world plant (22 pieces of debris) at N = 64 with one and two threads.

Each round times every contender once, for at least ``--sample`` seconds, in
an order that rotates from round to round; a contender's figure is the median
of its rounds, and a ratio is the median of the per-round ratios (both sides
of a round saw about the same load of this shared machine).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
if not any(v in os.environ for v in _BLAS_VARS):
    for _var in _BLAS_VARS:
        os.environ[_var] = "1"

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import pfpendulum as pf  # noqa: E402
import pfpendulum.envs  # noqa: E402

N = 64
OURS = "pfpendulum/DebrisCartPoleDiscrete-v0"


class Single:
    """One gymnasium env stepped with random discrete actions."""

    def __init__(self, env, seed=0):
        self.env = env
        self.env.reset(seed=seed)
        self.actions = np.random.default_rng(seed).integers(0, 2, size=4096)
        self.i = 0

    def run(self, steps):
        env, actions = self.env, self.actions
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(int(actions[self.i & 4095]))
            self.i += 1
            if term or trunc:
                env.reset()
        return steps


class Vector:
    """A vector env (autoresetting) stepped with random discrete actions."""

    def __init__(self, env, n, seed=0):
        self.env = env
        self.env.reset(seed=seed)
        self.actions = np.random.default_rng(seed).integers(0, 2, size=(256, n))
        self.n = n
        self.i = 0

    def run(self, steps):
        env, actions = self.env, self.actions
        for _ in range(steps):
            env.step(actions[self.i & 255])
            self.i += 1
        return steps * self.n


def envpool_vector():
    try:
        import envpool
    except ImportError:
        return None
    env = envpool.make_gymnasium("CartPole-v1", num_envs=N, batch_size=N)
    return Vector(env, N)


def contenders():
    world = {"plant": "world", "duration": 20.0}
    analytic = {"plant": "analytic", "duration": 20.0}
    out = {
        "gymnasium CartPole-v1, 1 env": Single(gym.make("CartPole-v1").unwrapped),
        "gymnasium CartPole-v1, SyncVectorEnv N=64": Vector(
            gym.make_vec("CartPole-v1", num_envs=N, vectorization_mode="sync"), N
        ),
    }
    pool = envpool_vector()
    if pool is not None:
        out["envpool CartPole-v1, N=64"] = pool
    out["ours analytic, 1 env"] = Single(gym.make(OURS, **analytic).unwrapped)
    for threads, label in [(None, "all cores"), (1, "1 thread")]:
        env = gym.make_vec(
            OURS, num_envs=N, vectorization_mode="vector_entry_point", threads=threads, **analytic
        )
        out[f"ours analytic, vector N=64, {label}"] = Vector(env, N)
    for threads in (1, 2):
        env = gym.make_vec(
            OURS, num_envs=N, vectorization_mode="vector_entry_point", threads=threads, **world
        )
        out[f"ours world, vector N=64, {threads} thread{'s' * (threads > 1)}"] = Vector(env, N)
    return out


def steps_for(c, sample):
    """Calls of ``run`` that last about ``sample`` seconds."""
    steps = 1
    while True:
        t0 = time.perf_counter()
        c.run(steps)
        if time.perf_counter() - t0 >= sample / 4:
            return steps * 4
        steps *= 2


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--rounds", type=int, default=None)
    parser.add_argument("--sample", type=float, default=None, help="seconds a sample (0.5)")
    args = parser.parse_args()
    rounds = args.rounds or (3 if args.quick else 7)
    sample = args.sample or (0.15 if args.quick else 0.5)
    cs = contenders()
    names = list(cs)
    sizes = {k: steps_for(c, sample) for k, c in cs.items()}
    rates = {k: [] for k in names}
    start = time.perf_counter()
    for r in range(rounds):
        order = names[r % len(names) :] + names[: r % len(names)]
        for k in order:
            t0 = time.perf_counter()
            n = cs[k].run(sizes[k])
            rates[k].append(n / (time.perf_counter() - t0))
    print(
        f"pfpendulum {pf.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}, "
        f"Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores; "
        f"{rounds} rounds of >= {sample} s a contender, {time.perf_counter() - start:.0f} s"
    )
    print(f"{'contender':48s} {'median steps/s':>15s} {'range':>22s}")
    for k in names:
        v = rates[k]
        print(f"{k:48s} {statistics.median(v):15,.0f} {min(v):10,.0f}-{max(v):<11,.0f}")

    def ratio(a, b):
        return statistics.median(x / y for x, y in zip(rates[a], rates[b], strict=True))

    peer = "envpool CartPole-v1, N=64" if "envpool CartPole-v1, N=64" in rates else None
    print()
    for ours in ("ours analytic, vector N=64, all cores", "ours analytic, vector N=64, 1 thread"):
        if peer:
            print(f"{ours} / envpool: {ratio(ours, peer):.2f}x (median of the rounds' ratios)")
        else:
            print(f"{ours}: envpool not installed; the issue quotes 245-300 k steps/s for it")
        print(
            f"{ours} / gymnasium SyncVectorEnv: "
            f"{ratio(ours, 'gymnasium CartPole-v1, SyncVectorEnv N=64'):.2f}x"
        )
    print(
        "ours world N=64, 2 threads / 1 thread: "
        f"{ratio('ours world, vector N=64, 2 threads', 'ours world, vector N=64, 1 thread'):.2f}x"
    )


if __name__ == "__main__":
    main()
