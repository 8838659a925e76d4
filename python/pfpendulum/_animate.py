"""``animate(episode, path)``: an episode's recorded frames as a GIF or an MP4.

The episode must have been run with ``Scenario(pose_every=n)``: its frames
are then every n-th control step and the last. Each frame is drawn by
``pfpendulum._draw.draw_frame`` (the environments' ``render`` draws the same),
labelled with its time. With ``debris_layout="endless"`` a frame holds the
cart, the pole and the ``round(4 * debris_per_metre)`` pieces nearest the cart
(the same count in every frame); with a patch, every piece.

A GIF is written with Pillow (which matplotlib brings). An MP4 needs
imageio-ffmpeg (``pip install 'pfpendulum[video]'``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ._core import Episode
from ._draw import check_size, draw_frame

#: The frame rate of a real-time animation at most; a faster recording plays
#: slower than real time by default.
DEFAULT_MAX_FPS = 50.0
#: A GIF stores a frame's duration in hundredths of a second, in 16 bits:
#: it plays between 100 and 1 / 655.35 frames a second.
GIF_FPS = (1.0 / 655.35, 100.0)


def _check(episode: Episode) -> None:
    if not isinstance(episode, Episode):
        raise TypeError(f"episode: must be an Episode, got {type(episode).__name__}")
    if episode.poses is None or episode.pose_time is None:
        raise ValueError(
            "episode: it recorded no frames; run it with Scenario(pose_every=n), n >= 1"
        )


def frames(episode: Episode, *, width: int = 640, height: int = 320) -> list[np.ndarray]:
    """Every recorded frame of ``episode`` drawn: RGB arrays of shape
    (height, width, 3), dtype uint8, one per entry of ``episode.pose_time``."""
    _check(episode)
    return list(_frames(episode, *check_size(width, height)))


def _frames(episode: Episode, width: int, height: int) -> Iterator[np.ndarray]:
    """The frames one at a time, so that a long episode is never held drawn."""
    kinds = episode.body_kinds
    for p, t in zip(episode.poses, episode.pose_time, strict=True):
        yield draw_frame(p, kinds, width=width, height=height, label=f"t = {t:.2f} s")


def animate(
    episode: Episode,
    path: str | Path,
    fps: float | None = None,
    *,
    width: int = 640,
    height: int = 320,
) -> Path:
    """Writes ``episode``'s frames to ``path``: a GIF (``.gif``) or an MP4
    (``.mp4``, with imageio-ffmpeg). ``fps`` is frames per second (None: real
    time, ``1 / (pose_every * dt)``, or 50 if that is faster; a GIF plays at
    most 100 and stores each frame's duration in hundredths of a second, so
    its rate is rounded to that). Returns the path."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path: must end in .gif or .mp4, got {str(path)!r}")
    _check(episode)
    scenario = episode.scenario
    if fps is None:
        fps = min(1.0 / (scenario.pose_every * scenario.dt), DEFAULT_MAX_FPS)
    if isinstance(fps, bool) or not isinstance(fps, numbers.Real):
        raise TypeError(f"fps: must be a number (frames a second), got {type(fps).__name__}")
    fps = float(fps)
    if not math.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps: must be a finite number > 0, got {fps!r}")
    if suffix == ".gif" and not GIF_FPS[0] <= fps <= GIF_FPS[1]:
        raise ValueError(f"fps: a GIF plays between 1/655.35 and 100 frames a second, got {fps!r}")
    width, height = check_size(width, height)
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"width, height: an MP4 needs even sides, got {width} x {height}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ImportError(
                "animate: an MP4 needs the package imageio-ffmpeg "
                "(pip install 'pfpendulum[video]'); a .gif path needs nothing more"
            ) from None
    images = _frames(episode, width, height)
    if suffix == ".gif":
        from PIL import Image

        # Pillow draws the rest from the iterator as it writes.
        pictures = (Image.fromarray(f) for f in images)
        first = next(pictures)
        first.save(
            path,
            save_all=True,
            append_images=pictures,
            duration=round(1000.0 / fps),
            loop=0,
        )
        return path
    writer = imageio_ffmpeg.write_frames(
        str(path), (width, height), fps=fps, macro_block_size=1, ffmpeg_log_level="error"
    )
    writer.send(None)
    for f in images:
        writer.send(np.ascontiguousarray(f))
    writer.close()
    return path
