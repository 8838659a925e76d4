"""One function per figure (matplotlib). Draws what it is given; computes nothing.

The figures are named after the paper's (Saito & Kobayashi 2013): Fig. 5 the
particle-count study; Figs 6-12 experiment 1; Figs 15-20 experiment 2. Each
time-series figure has one panel per interpretation (the literal law first).
Beyond the paper: Kaplan-Meier survival curves, survival against debris size,
and a summary of every paper setting.

Figures are made as ``matplotlib.figure.Figure`` objects, not through pyplot:
drawing a file needs no backend, so importing or calling this module leaves
the user's backend (a notebook's inline one, say) as it is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

DPI = 100


@dataclass(frozen=True)
class Line:
    """One line of a panel: x and y arrays, a legend label, a width."""

    x: np.ndarray
    y: np.ndarray
    label: str
    width: float = 1.2


@dataclass(frozen=True)
class Interval:
    """A proportion with its interval, drawn as a point or bar with error bars."""

    value: float
    low: float
    high: float


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def _series(
    path: Path,
    title: str,
    ylabel: str,
    panels: Mapping[str, Sequence[Line]],
    xlabel="time t (s)",
    cols: int | None = None,
) -> Path:
    """Time series, a panel per entry of ``panels``, ``cols`` panels a row (all
    of them in one row by default)."""
    cols = min(cols or len(panels), len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig = Figure(figsize=(5.0 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    for ax, (name, lines) in zip(axes.flat, panels.items(), strict=False):
        for line in lines:
            ax.plot(line.x, line.y, lw=line.width, label=line.label)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if len(lines) > 1:
            ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def particle_count(path: Path, panels: Mapping[str, Sequence[Line]]) -> Path:
    """Fig. 5: mean |phi_hat - phi| over trials at each time step, one line per K."""
    return _series(
        path,
        "Fig. 5: error of the angle estimate against the number of particles K",
        "mean |φ̂ − φ| (rad)",
        panels,
        xlabel="time step",
        cols=2,
    )


def angle(path: Path, title: str, panels: Mapping[str, Sequence[Line]]) -> Path:
    """Figs 6 and 8: the absolute pole angle |phi| against time."""
    return _series(path, title, "|φ| (rad)", panels)


def angle_and_estimate(path: Path, title: str, panels: Mapping[str, Sequence[Line]]) -> Path:
    """Figs 10, 15 and 18: the observed |phi| (thick) and the estimate phi_hat (thin)."""
    return _series(path, title, "angle (rad)", panels)


def position(path: Path, title: str, panels: Mapping[str, Sequence[Line]]) -> Path:
    """Figs 7, 9, 11, 16 and 19: the pole's centre of mass from the pivot, l sin(phi)."""
    return _series(path, title, "l·sin φ (m)", panels)


def force_estimate(path: Path, title: str, panels: Mapping[str, Sequence[Line]]) -> Path:
    """Figs 12, 17 and 20: the estimated force |f_hat| of eq (9)."""
    return _series(path, title, "|f̂| (N; applied force r·f̂)", panels)


def survival_curves(
    path: Path,
    panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    debris_count: int | str,
) -> Path:
    """Kaplan-Meier curves: one panel per law, one step curve (times, S from each
    time on) per debris size, ``debris_count`` pieces of each."""
    n = len(panels)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (name, curves) in zip(axes.flat, panels.items(), strict=False):
        for label, (t, s) in curves.items():
            ax.step(t, s, where="post", label=label)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("fraction still up")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, title="debris", title_fontsize=7)
    amount = f"{debris_count} pieces" if isinstance(debris_count, int) else debris_count
    fig.suptitle(f"Survival (Kaplan-Meier) over debris ({amount}), world plant", fontsize=10)
    return _save(fig, path)


def survival_by_size(
    path: Path,
    sizes_mm: Sequence[float],
    rates: Mapping[str, Sequence[Interval]],
    debris_count: int | str,
    title: str = "Survival against debris size, world plant",
    xlabel: str | None = None,
) -> Path:
    """Survival rate (Wilson 95 % CI) against the debris side, one line per law
    (``debris_count`` pieces of each size, or a text such as "11 a metre");
    with ``xlabel``, against whatever ``sizes_mm`` holds (a density, say)."""
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    amount = f"{debris_count} pieces" if isinstance(debris_count, int) else debris_count
    _rates(ax, sizes_mm, rates, xlabel or f"debris side (mm), {amount}")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def survival_by_size_panels(
    path: Path,
    sizes_mm: Sequence[float],
    panels: Mapping[str, Mapping[str, Sequence[Interval]]],
    xlabel: str,
    title: str,
) -> Path:
    """``survival_by_size`` with a panel per entry of ``panels`` (the same laws
    in each), one legend for all."""
    n = len(panels)
    fig = Figure(figsize=(4.6 * n + 2.6, 4.0))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (name, rates) in zip(axes, panels.items(), strict=True):
        _rates(ax, sizes_mm, rates, xlabel)
        ax.set_title(name, fontsize=9)
    axes[-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _rates(ax, sizes_mm: Sequence[float], rates: Mapping[str, Sequence[Interval]], xlabel: str):
    """Survival rates with their intervals against ``sizes_mm``, a line per law,
    the lines offset a little so that their bars do not hide each other."""
    xs = np.asarray(sizes_mm, dtype=float)
    spacing = float(np.min(np.diff(np.sort(xs)))) if xs.size > 1 else 1.0
    offsets = np.linspace(-0.15, 0.15, max(len(rates), 1)) * spacing
    for off, (law, cells) in zip(offsets, rates.items(), strict=True):
        # A cell the sweep left out (NaN) is not drawn.
        kept = np.array([np.isfinite(c.value) for c in cells], dtype=bool)
        cells = [c for c, k in zip(cells, kept, strict=True) if k]
        x = (xs + off)[kept]
        v = np.array([c.value for c in cells])
        err = np.array([[c.value - c.low for c in cells], [c.high - c.value for c in cells]])
        ax.errorbar(x, v, yerr=err, marker="o", ms=4, capsize=2, label=law)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("survival rate (Wilson 95 % CI)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)


@dataclass(frozen=True)
class Path_:
    """One cart's run over its debris: time, position, the steps in contact,
    and the pieces' starting centres (m) along the stretch it covered."""

    t: np.ndarray
    p: np.ndarray
    contact: np.ndarray
    debris_x: np.ndarray


def debris_path(path: Path, title: str, panels: Mapping[str, Path_]) -> Path:
    """The debris field with the cart's path over it: position against time,
    each piece a faint horizontal line at its starting x, the steps with a
    cart-debris contact marked on the path."""
    fig = Figure(figsize=(5.0 * len(panels), 3.8))
    axes = fig.subplots(1, len(panels), squeeze=False)
    for ax, (name, run) in zip(axes[0], panels.items(), strict=True):
        t0, t1 = float(run.t[0]), float(run.t[-1])
        if run.debris_x.size:
            ax.hlines(run.debris_x, t0, t1, colors="0.6", lw=0.4, alpha=0.5)
        ax.plot(run.t, run.p, lw=1.2, color="C0", label="cart position p")
        hit = np.asarray(run.contact, dtype=bool)
        if hit.any():
            ax.plot(run.t[hit], run.p[hit], ".", ms=2.5, color="C3", label="debris contact")
        ax.set_title(f"{name}: {run.debris_x.size} pieces passed", fontsize=9)
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("position (m); grey: debris")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def summary(path: Path, settings: Sequence[str], columns: Mapping[str, Sequence[Interval]]) -> Path:
    """Every paper setting: survival rate (Wilson 95 % CI) for each interpretation and plant."""
    fig = Figure(figsize=(8.0, 0.55 * len(settings) + 1.6))
    ax = fig.subplots()
    y = np.arange(len(settings))
    height = 0.8 / max(len(columns), 1)
    for i, (name, cells) in enumerate(columns.items()):
        v = np.array([c.value for c in cells])
        err = np.array([[c.value - c.low for c in cells], [c.high - c.value for c in cells]])
        ax.barh(
            y + (i - (len(columns) - 1) / 2) * height, v, height, xerr=err, capsize=2, label=name
        )
    ax.set_yticks(y, settings, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.02)
    ax.set_xlabel("survival rate (Wilson 95 % CI)")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title("The paper's settings: how often the pole stays up", fontsize=10)
    return _save(fig, path)
