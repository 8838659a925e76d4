"""The ``pfpendulum`` command.

``pfpendulum reproduce [--out DIR] [--quick] [--seeds N] [--side-seeds N]`` runs the paper's
experiments 1 and 2 and the particle-count study (and the survival statistics
beyond them), and writes the figures and report.md to DIR.

``pfpendulum animate [--FIELD VALUE ...] [--fps F] OUT`` runs one episode of
the scenario the options describe (every Scenario field is an option:
``--plant world --controller lqr --debris-layout endless``) and writes its
animation to OUT (``.gif``, or ``.mp4`` with imageio-ffmpeg).

``pfpendulum sweep [--law NAME ...] [--FIELD VALUE ...] [--seeds N] [--scheduler S] [--out DIR]``
runs a grid (laws x every value of each field given x seeds) through
``pf.sweep``, here or on a Dask cluster, and writes its table (Parquet, or
CSV without pyarrow) and survival figures to DIR.

``pfpendulum reproduce --scheduler local|ADDRESS`` runs the episodes on a
Dask cluster instead: a LocalCluster on this machine's cores, or the
scheduler at ADDRESS. The report is the same.

``pfpendulum demo`` runs the likelihood-sharing filter of section IV on a
synthetic swinging angle and prints how well it tracks it.
"""

from __future__ import annotations

import argparse
import ast
import sys
import time
from pathlib import Path

import numpy as np

from ._core import Scenario, SharedLikelihoodFilter, __version__
from ._laws import LAWS

#: The pose_every of ``animate`` when the options give none: 25 frames a
#: second at the default dt of 0.02 s.
ANIMATE_POSE_EVERY = 2


def demo(steps: int = 400, n_particles: int = 500, seed: int = 0) -> dict[str, float]:
    """Filters a noisy damped swing phi(t) with the paper's filter (K = 500,
    ranges of eqs 7-8) and returns the tracking error of the observed set."""
    t = np.arange(steps) * 0.02
    phi = 0.25 + 0.2 * np.exp(-0.3 * t) * np.sin(2.0 * np.pi * 0.5 * t)
    rng = np.random.default_rng(seed)
    ys = phi + rng.normal(0.0, 0.02, steps)
    filt = SharedLikelihoodFilter(n_particles=n_particles, seed=seed)
    est = filt.run(ys)
    err = np.abs(est[:, 0] - phi)
    return {
        "steps": float(steps),
        "n_particles": float(n_particles),
        "mean_abs_error_phi": float(err.mean()),
        "mean_abs_error_observation": float(np.abs(ys - phi).mean()),
        "final_phi_hat": float(est[-1, 0]),
        "final_f_hat": float(est[-1, 1]),
        "loglik": filt.loglik,
    }


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _reproduce(args: argparse.Namespace) -> int:
    from .paper import Config, reproduce

    if args.out.exists() and not args.out.is_dir():
        print(f"pfpendulum reproduce: --out {args.out} is not a directory", file=sys.stderr)
        return 2
    make = Config.quick if args.quick else Config.default
    kwargs = {"seeds": args.seeds} if args.seeds is not None else {}
    if args.side_seeds is not None:
        kwargs["side_seeds"] = args.side_seeds
    config = make(**kwargs)
    start = time.perf_counter()
    if args.scheduler is not None:
        if args.threads is not None:
            print(
                "pfpendulum reproduce: --threads is for this machine; with --scheduler "
                "each worker uses its own threads",
                file=sys.stderr,
            )
            return 2
        from ._sweep import dask_client

        try:
            with dask_client(args.scheduler) as client:
                _, paths = reproduce(args.out, config, executor=client)
        except (ImportError, TypeError, ValueError) as e:
            print(f"pfpendulum reproduce: {e}", file=sys.stderr)
            return 2
    else:
        _, paths = reproduce(args.out, config, threads=args.threads)
    print(f"wrote {len(paths)} files to {args.out} in {time.perf_counter() - start:.0f} s")
    print(f"  {args.out / 'report.md'}")
    return 0


def _field_value(text: str) -> object:
    """A Scenario field's value from the command line: a Python literal
    (``0.01``, ``None``, ``(-1, 1)``), or else the text itself (a name)."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def _add_animate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate",
        help="run one episode and write its animation (GIF, or MP4 with imageio-ffmpeg)",
        description="Every Scenario field is an option (docs/scenario.md); pose_every "
        f"defaults to {ANIMATE_POSE_EVERY} here.",
    )
    p.add_argument("out", type=Path, help="the file to write: .gif or .mp4")
    p.add_argument("--fps", type=float, default=None, help="frames a second (default: real time)")
    for info in Scenario.field_info():
        p.add_argument(
            "--" + info["name"].replace("_", "-"),
            dest="field_" + info["name"],
            type=_field_value,
            default=argparse.SUPPRESS,
            metavar=info["type"].split("[")[0].upper(),
            help=f"{info['doc']} Default: {info['default']!r}.",
        )


def _animate(args: argparse.Namespace) -> int:
    from ._animate import animate
    from ._core import run_episode

    fields = {k[len("field_") :]: v for k, v in vars(args).items() if k.startswith("field_")}
    fields.setdefault("pose_every", ANIMATE_POSE_EVERY)
    try:
        scenario = Scenario(**fields)
        episode = run_episode(scenario)
        path = animate(episode, args.out, fps=args.fps)
    except (TypeError, ValueError, ImportError) as e:
        print(f"pfpendulum animate: {e}", file=sys.stderr)
        return 2
    frames = 0 if episode.pose_time is None else len(episode.pose_time)
    print(f"wrote {path}: {frames} frames, {episode.end_reason} at t = {episode.time[-1]:.2f} s")
    return 0


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    from ._sweep.grid import DEFAULT_AXES, DEFAULT_LAWS

    p = sub.add_parser(
        "sweep",
        help="run a grid of laws x fields x seeds; write its table and survival figures",
        description="The grid is every law x every combination of the values given "
        "for each field x the seeds. Every Scenario field but seed is an option taking "
        "one value or more (docs/scenario.md); a field given overrides the law's value "
        f"of it. Without them: {DEFAULT_AXES}.",
    )
    p.add_argument(
        "--law",
        nargs="+",
        choices=list(LAWS),
        default=list(DEFAULT_LAWS),
        help=f"the laws (default: {' '.join(DEFAULT_LAWS)}); pf and eom are the literal laws",
    )
    p.add_argument("--seeds", type=_positive_int, default=10, help="seeds 0..N-1 (default 10)")
    p.add_argument("--out", type=Path, default=Path("sweep"), help="output directory")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="local|ADDRESS",
        help="run on Dask: 'local' (a LocalCluster on this machine's cores) or a "
        "scheduler's address; default: this machine's cores without Dask",
    )
    p.add_argument(
        "--chunk-size", type=_positive_int, default=None, help="scenarios per task (default: auto)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    for info in Scenario.field_info():
        if info["name"] == "seed":
            continue
        p.add_argument(
            "--" + info["name"].replace("_", "-"),
            dest="field_" + info["name"],
            type=_field_value,
            nargs="+",
            default=argparse.SUPPRESS,
            metavar=info["type"].split("[")[0].upper(),
            help=f"{info['doc']} Default: {info['default']!r}.",
        )


def _sweep(args: argparse.Namespace) -> int:
    from ._sweep.grid import DEFAULT_AXES, GridError, describe, run_grid

    given = {k[len("field_") :]: v for k, v in vars(args).items() if k.startswith("field_")}
    axes = {**DEFAULT_AXES, **given}
    run = {
        "laws": args.law,
        "seeds": range(args.seeds),
        "axes": axes,
        "out": args.out,
        "chunk_size": args.chunk_size,
        "progress": not args.no_progress,
    }
    if args.out.exists() and not args.out.is_dir():
        print(f"pfpendulum sweep: --out {args.out} is not a directory", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        if args.scheduler is not None:
            from ._sweep import dask_client

            with dask_client(args.scheduler) as client:
                frame, paths = run_grid(**run, executor=client)
        else:
            frame, paths = run_grid(**run)
    except GridError as e:
        # Some scenarios failed in the run: the others' table is written.
        print(f"pfpendulum sweep: {e}", file=sys.stderr)
        print(describe(e.frame, axes))
        for path in e.paths:
            print(f"  {path}")
        return 1
    except (TypeError, ValueError, ImportError) as e:
        print(f"pfpendulum sweep: {e}", file=sys.stderr)
        return 2
    print(describe(frame, axes))
    print(
        f"wrote {len(frame)} rows and {len(paths) - 1} figures to {args.out} in "
        f"{time.perf_counter() - start:.0f} s"
    )
    for path in paths:
        print(f"  {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pfpendulum", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pfpendulum {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p_demo = sub.add_parser("demo", help="track a synthetic pole angle with the paper's filter")
    p_demo.add_argument("--steps", type=int, default=400)
    p_demo.add_argument("--particles", type=int, default=500)
    p_demo.add_argument("--seed", type=int, default=0)
    p_rep = sub.add_parser(
        "reproduce", help="run the paper's experiments; write figures and report.md"
    )
    p_rep.add_argument("--out", type=Path, default=Path("reproduction"), help="output directory")
    p_rep.add_argument(
        "--quick", action="store_true", help="fewer seeds and 5 s episodes (about 30 s)"
    )
    p_rep.add_argument(
        "--seeds", type=_positive_int, default=None, help="seeds per setting (default 20, quick 3)"
    )
    p_rep.add_argument(
        "--side-seeds",
        type=_positive_int,
        default=None,
        help="seeds per cell beside the verdicts: PhysX and 5 m grounds, sweeps (10; quick 2)",
    )
    p_rep.add_argument(
        "--threads", type=_positive_int, default=None, help="worker threads (default: all cores)"
    )
    p_rep.add_argument(
        "--scheduler",
        default=None,
        metavar="local|ADDRESS",
        help="run on Dask: 'local' starts a LocalCluster on this machine's cores, an "
        "address (tcp://host:8786) connects to a running scheduler (extra [dask])",
    )
    _add_animate(sub)
    _add_sweep(sub)
    args = parser.parse_args(argv)
    if args.command == "animate":
        return _animate(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "reproduce":
        return _reproduce(args)
    if args.command == "demo":
        result = demo(args.steps, args.particles, args.seed)
        print("likelihood-sharing filter (Saito & Kobayashi 2013, section IV)")
        for key, value in result.items():
            print(f"  {key:28s} {value:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
