"""Prints one SHA-256 over every output of a fixed set of seeded runs: episodes
of each plant, law, layout and preset (with poses), the step API, the vector
env, and the filters. A change that must keep every bit (a restructure, a
dependency upgrade) leaves the digest unchanged.

    python tools/fingerprint.py            # the digest, and one line a part
    python tools/fingerprint.py --verbose  # also each run's own digest
    python tools/fingerprint.py --without debris_tunnelled cart_ccd  # leave keys out

``--without`` leaves the named keys out of every episode and scenario before
hashing: a change that adds a recorded array or a Scenario field (and must
keep every other bit) then gives the digest from before it.

The parts are printed with their own digests, so that a change names what it
moved. Runs on the installed extension; about 20 s on 2 cores.
"""

from __future__ import annotations

import argparse
import hashlib
import sys

import numpy as np

import pfpendulum as pf


def _feed(h, value) -> None:
    """Feeds a value's exact bits (arrays by dtype, shape and bytes)."""
    if isinstance(value, dict):
        for k in sorted(value):
            h.update(str(k).encode())
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(f"seq{len(value)}".encode())
        for v in value:
            _feed(h, v)
    elif isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(value, float):
        h.update(np.float64(value).tobytes())
    elif value is None or isinstance(value, (bool, int, str)):
        h.update(repr(value).encode())
    else:
        _feed(h, repr(value))


WITHOUT: set[str] = set()
"""The keys left out of episodes and scenarios (--without)."""


def episode_value(ep) -> dict:
    d = {k: v for k, v in ep.to_dict().items() if k not in WITHOUT}
    d["scenario"] = {k: v for k, v in ep.scenario.to_dict().items() if k not in WITHOUT}
    return d


def scenarios() -> list[pf.Scenario]:
    out = []
    for controller in ("pf", "eom", "lqr", "none"):
        for plant in ("analytic", "world"):
            for seed in (0, 1):
                out.append(
                    pf.Scenario(
                        plant=plant,
                        controller=controller,
                        duration=2.0,
                        seed=seed,
                        sensor_noise=0.01,
                        pose_every=5,
                    )
                )
    for preset in ("rapier", "physx2", "physx3"):
        for size in (0.005, 0.01):
            out.append(
                pf.Scenario(
                    world_preset=preset,
                    controller="lqr",
                    debris_layout="endless",
                    debris_size=size,
                    duration=3.0,
                    seed=3,
                    pose_every=7,
                )
            )
    # The pf variant that drives fast over the endless field, and a patch it leaves.
    variant = {
        "position_signal": "cart",
        "angle_input": "signed",
        "force_sign": "flipped",
        "force_scale": 40.0,
    }
    for layout in ("endless", "patch"):
        out.append(pf.Scenario(debris_layout=layout, duration=4.0, seed=5, pose_every=3, **variant))
    for integrator in ("euler", "semi-implicit", "rk4"):
        out.append(pf.Scenario(plant="analytic", integrator=integrator, duration=2.0, seed=2))
    # Ends other than the duration.
    out.append(pf.Scenario(plant="analytic", controller="none", duration=5.0, pose_every=4))
    out.append(
        pf.Scenario(
            plant="analytic",
            controller="eom",
            duration=0.1,
            debris_count=5,
            pose_every=3,
            force_scale=1e308,
        )
    )
    return out


def episodes() -> list:
    return [episode_value(e) for e in pf.run_episodes(scenarios(), threads=2)]


def stepping() -> list:
    sim = pf.Simulator(pf.Scenario(controller="lqr", debris_layout="endless", seed=4))
    law = pf.Controller(pf.Scenario(controller="pf", seed=4))
    state = sim.reset(seed=9)
    out = [state]
    for _ in range(100):
        if sim.done:
            break
        state = sim.step(law.act(state, sim.observe()))
        out += [state, sim.poses()]
    # A Python controller in the loop, and the debris a world starts with.
    ep = pf.run_episode(
        pf.Scenario(duration=1.0, seed=7, pose_every=2), controller=lambda s, a: 30.0 * a + s[1]
    )
    out.append(episode_value(ep))
    out.append(pf.debris_layout(pf.Scenario(debris_layout="endless", seed=8), -20.0, 20.0))
    return out


def vector() -> list:
    try:
        from pfpendulum.envs import DebrisCartPoleVector
    except ImportError:
        return ["no gymnasium"]
    # The paper's fixed start, which the envs had by default before issue 23
    # (they draw one per episode now, as CartPole): the digest compares across.
    fixed = {"initial_angle": 0.1, "initial_spread": (0.0, 0.0, 0.0, 0.0)}
    env = DebrisCartPoleVector(3, debris_layout="endless", action_type="continuous", **fixed)
    out = [env.reset(seed=11)[0]]
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, reward, term, trunc, _info = env.step(rng.uniform(-1, 1, size=(3, 1)))
        out += [obs, reward, term, trunc]
    env.close()
    return out


def filters() -> list:
    model = pf.LinearGaussianModel(
        F=[[1.0, 0.1], [0.0, 1.0]],
        G=[[1.0, 0.0], [0.0, 1.0]],
        H=[[1.0, 0.0]],
        Q=[[0.01, 0.0], [0.0, 0.1]],
        R=[[0.5]],
        m0=[0.0, 0.0],
        P0=[[1.0, 0.0], [0.0, 1.0]],
    )
    xs, ys = model.simulate(100, seed=1)
    out = [xs, ys]
    for scheme in pf.RESAMPLING_SCHEMES:
        res = pf.BootstrapFilter(
            model, n_particles=700, seed=2, resampling=scheme, ess_threshold=0.5
        ).run(ys)
        out += [res.mean, res.cov, res.loglik, res.ess, res.resampled]
        out.append(pf.resample(np.linspace(0.1, 1.0, 50), scheme, seed=3))
    kf = pf.kalman_filter(model, ys)
    out += [kf.mean, kf.cov, kf.loglik]
    shared = pf.SharedLikelihoodFilter(n_particles=500, seed=0)
    out.append(shared.run(0.2 + 0.02 * np.random.default_rng(0).standard_normal(200)))
    out += [shared.particles, shared.weights, shared.loglik]
    out.append(pf.f1(np.linspace(-1, 7, 33)))
    return out


PARTS = {"episodes": episodes, "stepping": stepping, "vector": vector, "filters": filters}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--verbose", action="store_true", help="each run's digest too")
    parser.add_argument("--without", nargs="*", default=[], help="keys to leave out")
    args = parser.parse_args(argv)
    WITHOUT.update(args.without)
    total = hashlib.sha256()
    for name, make in PARTS.items():
        values = make()
        part = hashlib.sha256()
        for i, v in enumerate(values):
            one = hashlib.sha256()
            _feed(one, v)
            part.update(one.digest())
            if args.verbose:
                print(f"  {name}[{i}] {one.hexdigest()[:16]}")
        print(f"{name:9s} {part.hexdigest()[:16]}  ({len(values)} values)")
        total.update(part.digest())
    print(f"all       {total.hexdigest()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
