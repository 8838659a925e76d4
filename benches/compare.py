"""Side-by-side timings of pfpendulum against named peers, in one process.

    python benches/compare.py            # full run (about a minute)
    python benches/compare.py --quick    # smaller sizes and fewer repeats
    python benches/compare.py --only python-model   # one section

1. ``SharedLikelihoodFilter.run`` against a plain vectorised numpy implementation
   of the same steps (section IV: predict, sort, weigh, share, resample).
2. ``BootstrapFilter.run`` against the bootstrap filter of ``particles``
   (N. Chopin), on the same 2-D linear-Gaussian model, resampling every step.
3. ``resample`` against ``particles.resampling`` and ``filterpy.monte_carlo``.
4. ``BootstrapFilter.run`` over a model written in Python: particles' ``StochVol``
   at K = 1000, through ``from_particles`` (with and without its native
   normals) and as a hand-written protocol model, against particles' own SMC
   and against a plain vectorised numpy bootstrap loop of the same model (all
   five interleaved, 100 steps, resampling every step).
5. ``BootstrapFilter.run`` over a ``CompiledModel`` (numba): StochVol at K = 1000
   against particles' SMC, the protocol model of 4 and the numpy loop
   (interleaved); at K = 100 000 on two threads against one (and the bits of
   both); and the first call, numba's compile included, in a fresh interpreter.

Each figure is the median of several repeats, single-threaded. The machine is
shared and noisy, and its load drifts within seconds, so the two sides of a
comparison run *interleaved* (ours, peer, ours, peer, ...), and the speed-up is
the median of the ratios of adjacent pairs: both sides of a pair saw about the
same load. Peers that are not installed are skipped (``pip install
'.[bench]'`` installs them).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

# Single-threaded on both sides: numpy's BLAS (the peer's `sets @ w`) would
# otherwise take the second core, and its threads spin after each call, on the
# core pfpendulum runs on. Set before numpy is imported, unless any of these
# variables is already set (then all are left as they are).
_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
if not any(v in os.environ for v in _BLAS_VARS):
    for _var in _BLAS_VARS:
        os.environ[_var] = "1"

import numpy as np  # noqa: E402

import pfpendulum as pf  # noqa: E402


def per_call(fn, number: int) -> float:
    """Wall time of one call of ``fn``, timed over ``number`` calls in a row."""
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def calls_for(fn, min_time: float = 0.02) -> int:
    """How many calls in a row take at least ``min_time`` seconds (as timeit's
    autorange does), so that a sample is not dominated by a cold cache."""
    number = 1
    while per_call(fn, number) * number < min_time:
        number *= 2
    return number


def paired_times(ours, peer, repeats: int) -> tuple[float, float, float]:
    """Times ``ours`` and ``peer`` interleaved: ``repeats`` pairs of samples (made
    odd, so that the median is one pair's), each sample a batch of calls lasting
    at least 20 ms, the side that goes first alternating from pair to pair.
    Returns the median time per call of each, and the median of the per-pair
    ratios peer/ours (the speed-up)."""
    repeats |= 1
    n_ours, n_peer = calls_for(ours), calls_for(peer)
    t_ours, t_peer = [], []
    for i in range(repeats):
        if i % 2 == 0:
            t_ours.append(per_call(ours, n_ours))
            t_peer.append(per_call(peer, n_peer))
        else:
            t_peer.append(per_call(peer, n_peer))
            t_ours.append(per_call(ours, n_ours))
    ratio = statistics.median(p / o for o, p in zip(t_ours, t_peer, strict=True))
    return statistics.median(t_ours), statistics.median(t_peer), ratio


def grouped_times(sides: dict, repeats: int) -> dict:
    """``paired_times`` for more than two sides: every round times each side once
    (a batch of at least 20 ms), in an order that rotates from round to round.
    Returns, for each side, the median time per call and the list of its
    per-round times, so that ratios can be taken within rounds."""
    repeats |= 1
    names = list(sides)
    numbers = {n: calls_for(sides[n]) for n in names}
    times = {n: [] for n in names}
    for i in range(repeats):
        for n in names[i % len(names) :] + names[: i % len(names)]:
            times[n].append(per_call(sides[n], numbers[n]))
    return {n: (statistics.median(times[n]), times[n]) for n in names}


def round_ratio(times: dict, peer: str, ours: str) -> float:
    """The median over rounds of peer / ours (both timed in the same round)."""
    return statistics.median(p / o for p, o in zip(times[peer][1], times[ours][1], strict=True))


# --- 1. the likelihood-sharing filter -------------------------------------------------


class NumpyShared:
    """The paper's steps 2-7 vectorised with numpy: the peer for section IV."""

    def __init__(self, k, ranges, process_std, observation_std, seed):
        self.rng = np.random.default_rng(seed)
        lo = np.array([r[0] for r in ranges])[:, None]
        hi = np.array([r[1] for r in ranges])[:, None]
        self.sets = lo + (hi - lo) * self.rng.random((len(ranges), k))
        self.std = np.asarray(process_std, dtype=float)[:, None]
        self.sigma = observation_std

    def step(self, y):
        k = self.sets.shape[1]
        sets = self.sets + self.std * self.rng.standard_normal(self.sets.shape)  # step 2
        sets.sort(axis=1)  # step 3
        lw = -0.5 * ((y - sets[0]) / self.sigma) ** 2  # step 5
        w = np.exp(lw - lw.max())
        w /= w.sum()  # step 6: one weight vector for every set
        estimate = sets @ w
        positions = (self.rng.random() + np.arange(k)) / k  # step 7, systematic
        idx = np.searchsorted(np.cumsum(w), positions, side="right")
        np.minimum(idx, k - 1, out=idx)
        self.sets = sets[:, idx]
        return estimate

    def run(self, ys):
        return np.array([self.step(y) for y in ys])


def bench_shared(sizes, repeats):
    rows = []
    cfg = {"ranges": [(0.0, 0.5), (0.0, 10.0)], "process_std": [0.01, 0.2], "observation_std": 0.02}
    for k in sizes:
        steps = max(5, min(2000, 2_000_000 // k))
        ys = 0.25 + 0.2 * np.sin(np.arange(steps) * 0.05)
        ours = pf.SharedLikelihoodFilter(n_particles=k, seed=1, **cfg)
        peer = NumpyShared(k, seed=1, **cfg)
        t_ours, t_peer, ratio = paired_times(
            lambda f=ours, ys=ys: f.run(ys), lambda f=peer, ys=ys: f.run(ys), repeats
        )
        rows.append(("shared step", k, "numpy", t_ours / steps, t_peer / steps, ratio))
    return rows


# --- 2. the bootstrap filter ------------------------------------------------------------


def lg_model():
    F = np.array([[1.0, 0.1], [0.0, 1.0]])
    G = np.eye(2)
    H = np.array([[1.0, 0.0]])
    Q = 0.01 * np.eye(2)
    R = np.array([[0.25]])
    return F, G, H, Q, R, np.zeros(2), np.eye(2)


def particles_smc(fk, k: int) -> float:
    """One run of particles' SMC on ``fk`` with K = k, systematic resampling at
    every step, nothing stored: the peer of every bootstrap bench here."""
    import particles

    alg = particles.SMC(
        fk=fk,
        N=k,
        resampling="systematic",
        ESSrmin=1.0,
        store_history=False,
        collect=None,
        verbose=False,
    )
    alg.run()
    return alg.logLt


def bench_bootstrap(sizes, repeats, steps=100):
    try:
        from particles import kalman
        from particles import state_space_models as ssm
    except ImportError:
        print("particles is not installed: skipping the bootstrap comparison")
        return []
    F, G, H, Q, R, m0, P0 = lg_model()
    model = pf.LinearGaussianModel(F, G, H, Q, R, m0, P0)
    _, ys = model.simulate(steps, seed=9)
    peer_model = kalman.MVLinearGauss(F=F, G=H, covX=G @ Q @ G.T, covY=R, mu0=m0, cov0=P0)
    data = list(ys)
    rows = []
    for k in sizes:
        ours = pf.BootstrapFilter(model, n_particles=k, ess_threshold=1.0, seed=1)
        fk = ssm.Bootstrap(ssm=peer_model, data=data)

        def peer(fk=fk, k=k):
            return particles_smc(fk, k)

        t_ours, t_peer, ratio = paired_times(lambda f=ours: f.run(ys), peer, repeats)
        rows.append(("bootstrap step", k, "particles", t_ours / steps, t_peer / steps, ratio))
    return rows


# --- 3. resampling ----------------------------------------------------------------------


def bench_resample(sizes, repeats):
    peers = {}
    try:
        from particles import resampling as pr

        peers["particles"] = {
            "systematic": pr.systematic,
            "stratified": pr.stratified,
            "multinomial": pr.multinomial,
            "residual": pr.residual,
        }
    except ImportError:
        print("particles is not installed: skipping its resampling")
    try:
        from filterpy import monte_carlo as fm

        peers["filterpy"] = {
            "systematic": fm.systematic_resample,
            "stratified": fm.stratified_resample,
            "multinomial": fm.multinomial_resample,
            "residual": fm.residual_resample,
        }
    except ImportError:
        print("filterpy is not installed: skipping its resampling")
    rows = []
    rng = np.random.default_rng(0)
    for k in sizes:
        w = rng.random(k)
        w /= w.sum()
        for scheme in ("systematic", "stratified", "multinomial", "residual"):
            for name, fns in peers.items():
                t_ours, t_peer, ratio = paired_times(
                    lambda w=w, s=scheme: pf.resample(w, s, seed=1),
                    lambda w=w, fn=fns[scheme]: fn(w),
                    repeats,
                )
                rows.append((f"resample {scheme}", k, name, t_ours, t_peer, ratio))
    return rows


# --- 4. a model written in Python: StochVol ----------------------------------------------

LOG_2PI = float(np.log(2 * np.pi))


class StochVolModel:
    """particles' StochVol, X_t = mu + rho (X_{t-1} - mu) + sigma U_t, Y_t ~ N(0, e^{X_t}),
    written by hand for the protocol: one numpy expression a method."""

    def __init__(self, mu, rho, sigma):
        self.mu, self.rho, self.sigma = mu, rho, sigma
        self.sig0 = sigma / np.sqrt(1 - rho**2)

    def initial(self, rng, n):
        return self.mu + self.sig0 * rng.standard_normal((n, 1))

    def transition(self, t, x, rng):
        return self.mu + self.rho * (x - self.mu) + self.sigma * rng.standard_normal(x.shape)

    def log_likelihood(self, t, x, y):
        x = x[:, 0]
        return -0.5 * (LOG_2PI + x + y * y * np.exp(-x))


def numpy_stochvol(ys, k, mu, rho, sigma, seed):
    """The same bootstrap filter as a plain vectorised numpy loop: systematic
    resampling at every step, the log-likelihood, the ESS and the weighted mean
    and variance at each step (what ``FilterResult`` holds)."""
    rng = np.random.default_rng(seed)
    x = mu + sigma / np.sqrt(1 - rho**2) * rng.standard_normal(k)
    w = np.full(k, 1.0 / k)
    loglik, out = 0.0, np.empty((len(ys), 3))
    positions = np.arange(k)
    for t, y in enumerate(ys):
        if t > 0:
            idx = np.searchsorted(np.cumsum(w), (rng.random() + positions) / k, side="right")
            np.minimum(idx, k - 1, out=idx)
            x = mu + rho * (x[idx] - mu) + sigma * rng.standard_normal(k)
        lw = -0.5 * (LOG_2PI + x + y * y * np.exp(-x))
        top = lw.max()
        w = np.exp(lw - top)
        total = w.sum()
        loglik += top + np.log(total / k)
        w /= total
        mean = w @ x
        out[t] = (mean, w @ (x - mean) ** 2, 1.0 / (w @ w))
    return loglik, out


def bench_python_model(repeats, k=1000, steps=100):
    try:
        from particles import state_space_models as ssm
    except ImportError:
        print("particles is not installed: skipping the Python-model comparison")
        return []
    params = {"mu": -1.02, "rho": 0.9702, "sigma": 0.178}  # particles' defaults
    sv = ssm.StochVol(**params)
    np.random.seed(3)
    _, data = sv.simulate(steps)
    ys = np.array(data, dtype=float).ravel()
    hand = pf.BootstrapFilter(StochVolModel(**params), n_particles=k, ess_threshold=1.0, seed=1)
    wrapped = pf.BootstrapFilter(pf.from_particles(sv), n_particles=k, ess_threshold=1.0, seed=1)
    # particles' own rvs (np.random) and logpdf (scipy.stats) for every draw and weight.
    literal = pf.BootstrapFilter(
        pf.from_particles(sv, native_normal=False), n_particles=k, ess_threshold=1.0, seed=1
    )
    fk = ssm.Bootstrap(ssm=sv, data=data)

    def smc():
        return particles_smc(fk, k)

    model, rng = StochVolModel(**params), np.random.default_rng(1)
    x0 = model.initial(rng, k)

    def callbacks():
        """The hand-written model's own numpy work in a run, with no filter:
        the floor of any filter that calls it (transition T - 1 times, the
        log-likelihood T times)."""
        x = x0
        for t, y in enumerate(ys):
            if t > 0:
                x = model.transition(t, x, rng)
            model.log_likelihood(t, x, y)

    times = grouped_times(
        {
            "callbacks": callbacks,
            "hand": lambda: hand.run(ys),
            "wrapped": lambda: wrapped.run(ys),
            "literal": lambda: literal.run(ys),
            "particles": smc,
            "numpy": lambda: numpy_stochvol(ys, k, seed=1, **params),
        },
        repeats,
    )
    floor = times["callbacks"][0]
    print(
        f"StochVol, K = {k}: the protocol model's callbacks alone take {fmt(floor / steps)} a "
        f"step, {floor / times['hand'][0]:.0%} of the filter's run; a filter costing nothing "
        f"would be {round_ratio(times, 'particles', 'callbacks'):.1f}× faster than particles "
        f"and {round_ratio(times, 'numpy', 'callbacks'):.1f}× faster than the numpy loop"
    )
    rows = []
    for ours, what in (
        ("hand", "protocol model"),
        ("wrapped", "from_particles"),
        ("literal", "from_particles(native_normal=False)"),
    ):
        for peer in ("particles", "numpy"):
            rows.append(
                (
                    f"StochVol, {what}, per step",
                    k,
                    peer,
                    times[ours][0] / steps,
                    times[peer][0] / steps,
                    round_ratio(times, peer, ours),
                )
            )
    return rows


# --- 5. a compiled model: StochVol through numba ---------------------------------------

COMPILE_PROBE = """
import time
t0 = time.perf_counter()
import numpy as np
from pfpendulum import BootstrapFilter, models
model = models.stochvol()
t1 = time.perf_counter()
BootstrapFilter(model, n_particles=1000, seed=1).run(np.zeros(100))
t2 = time.perf_counter()
models.stochvol(mu=-1.0)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def bench_compiled(repeats, k=1000, steps=100, big=100_000):
    """``pfpendulum.models.stochvol()`` (a CompiledModel) against particles' SMC,
    this package's numpy-protocol model and the plain numpy loop, all
    interleaved (K = 1000, systematic resampling every step); then K = 100 000
    on one thread against two, interleaved, with the bits compared; then the
    first call, numba's compile included, in a fresh interpreter."""
    import subprocess
    import sys

    try:
        from particles import state_space_models as ssm

        from pfpendulum import models
    except ImportError:
        print("particles or numba is not installed: skipping the compiled-model comparison")
        return []
    params = {"mu": -1.02, "rho": 0.9702, "sigma": 0.178}
    sv = ssm.StochVol(**params)
    np.random.seed(3)
    _, data = sv.simulate(steps)
    ys = np.array(data, dtype=float).ravel()
    compiled = pf.BootstrapFilter(models.stochvol(**params), n_particles=k, seed=1, threads=1)
    hand = pf.BootstrapFilter(StochVolModel(**params), n_particles=k, seed=1)
    fk = ssm.Bootstrap(ssm=sv, data=data)
    times = grouped_times(
        {
            "compiled": lambda: compiled.run(ys),
            "hand": lambda: hand.run(ys),
            "particles": lambda: particles_smc(fk, k),
            "numpy": lambda: numpy_stochvol(ys, k, seed=1, **params),
        },
        repeats,
    )
    rows = [
        (
            "StochVol, CompiledModel, per step",
            k,
            peer,
            times["compiled"][0] / steps,
            times[peer][0] / steps,
            round_ratio(times, peer, "compiled"),
        )
        for peer in ("particles", "hand", "numpy")
    ]
    # The step's split: the two compiled callbacks over K particles, called
    # through ctypes, less the same two calls over no particle (ctypes' own
    # cost, some 4 µs), against the whole step; the rest is the filter's own
    # work (noise, weights, moments, resampling) and the run's fixed cost.
    # Fastest of 15 batches each (a difference of medians drowns in the noise).
    import ctypes
    import timeit

    kernel = models.stochvol(**params)._compiled_kernel.cfuncs
    rng = np.random.default_rng(0)
    x_prev, x = rng.standard_normal(k) - 1.0, np.empty(k)
    z, u, y, out = rng.standard_normal(k), np.empty(1), np.array([0.5]), np.empty(k)
    par = np.array(list(params.values()))
    p = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (x_prev, x, par, z, u, y, out)]
    move, weigh = kernel[1].ctypes, kernel[2].ctypes

    def callbacks(n):
        move(1, n, p[0], p[1], 1, p[2], 3, p[3], 1, p[4], 0)
        weigh(1, n, p[1], 1, p[5], 1, p[2], 3, p[6])

    def fastest(fn, number):
        return min(timeit.repeat(fn, number=number, repeat=15)) / number

    floor = fastest(lambda: callbacks(k), 500) - fastest(lambda: callbacks(0), 500)
    step = fastest(lambda: compiled.run(ys), 5) / steps
    print(
        f"StochVol, K = {k} (fastest of 15): the compiled transition and log-likelihood take "
        f"{fmt(floor)} of the {fmt(step)} step ({floor / step:.0%}); the filter's own work "
        f"is the rest"
    )
    one = pf.BootstrapFilter(models.stochvol(**params), n_particles=big, seed=1, threads=1)
    two = pf.BootstrapFilter(models.stochvol(**params), n_particles=big, seed=1, threads=2)
    a, b = one.run(ys), two.run(ys)
    same = all(np.array_equal(getattr(a, n), getattr(b, n)) for n in ("mean", "cov", "ess"))
    same = same and a.loglik == b.loglik
    print(f"StochVol, K = {big:,}: 1 and 2 threads give the same bits: {same}")
    # Three times the pairs: a pair is cheap, and the two-thread side is the
    # more exposed to a neighbour's load on the other core.
    t_two, t_one, ratio = paired_times(lambda: two.run(ys), lambda: one.run(ys), 3 * repeats)
    rows.append(
        (
            "StochVol, CompiledModel, 2 threads, per step",
            big,
            "1 thread",
            t_two / steps,
            t_one / steps,
            ratio,
        )
    )
    firsts = []
    for _ in range(3):
        out = subprocess.run(
            [sys.executable, "-c", COMPILE_PROBE], capture_output=True, text=True, check=True
        )
        firsts.append([float(v) for v in out.stdout.split()])
    build, first_run, second = (statistics.median(f[i] for f in firsts) for i in range(3))
    print(
        f"StochVol, first call in a fresh interpreter (median of 3): import and compile "
        f"{fmt(build)}, first run of 100 steps at K = 1000 {fmt(first_run)}; a second "
        f"model over the same functions {fmt(second)} (nothing is compiled again)"
    )
    return rows


def fmt(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument(
        "--only",
        choices=["shared", "bootstrap", "resample", "python-model", "compiled"],
        default=None,
    )
    args = parser.parse_args()
    repeats = args.repeats or (3 if args.quick else 7)
    shared_sizes = [500, 10_000] if args.quick else [50, 100, 500, 10_000, 1_000_000]
    boot_sizes = [1000] if args.quick else [1000, 100_000]
    res_sizes = [500] if args.quick else [500, 1_000_000]
    print(
        f"pfpendulum {pf.__version__}, numpy {np.__version__}, python {platform.python_version()}"
    )
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus")
    blas = ", ".join(f"{v}={os.environ.get(v, 'unset')}" for v in _BLAS_VARS)
    print(f"BLAS threads: {blas}")
    benches = {
        "shared": lambda: bench_shared(shared_sizes, repeats),
        "bootstrap": lambda: bench_bootstrap(boot_sizes, repeats),
        "resample": lambda: bench_resample(res_sizes, repeats),
        "python-model": lambda: bench_python_model(repeats),
        "compiled": lambda: bench_compiled(repeats),
    }
    rows = []
    for name, bench in benches.items():
        if args.only in (None, name):
            rows += bench()
    print()
    print("| what | K | peer | pfpendulum | peer time | speed-up |")
    print("|---|---:|---|---:|---:|---:|")
    for what, k, peer, t_ours, t_peer, ratio in rows:
        print(f"| {what} | {k:,} | {peer} | {fmt(t_ours)} | {fmt(t_peer)} | {ratio:.1f}× |")


if __name__ == "__main__":
    main()
