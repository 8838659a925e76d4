"""One drawing of the world's bodies, shared by the environments' ``render``
and ``animate``: a frame from the poses the core records (``Episode.poses``,
``Simulator.poses()``), each body ``[x, y, angle, half_width, half_height]``
(m, m, rad counter-clockwise, m, m; the ground's top is y = 0).

The camera follows the cart: the view is ``6 l`` wide (3 m for the paper's
l = 0.5 m), centred on the cart, with ground ticks every 0.5 m so that the
cart's motion shows. Debris smaller than two pixels is drawn two pixels wide,
so that the paper's 5 mm pieces stay visible. Drawn with Pillow (which
matplotlib brings); no backend is involved.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

SKY = (250, 250, 252)
GROUND = (120, 120, 120)
TICK = (90, 90, 90)
COLOURS = {"cart": (40, 90, 170), "pole": (200, 120, 40), "debris": (30, 30, 30)}
TEXT = (20, 20, 20)
#: The smallest side (px) a body is drawn with.
MIN_SIDE_PX = 2.0
#: Bodies with a corner this far (px) from the view are left out.
FAR_PX = 1e6
#: Ground ticks, m apart.
TICK_SPACING = 0.5


def _corners(body: np.ndarray) -> np.ndarray:
    """The four corners (m) of a body's box, counter-clockwise."""
    x, y, angle, hw, hh = body
    c, s = np.cos(angle), np.sin(angle)
    local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


#: The sides a frame may have, px: a 4096 x 4096 frame is 48 MiB.
MIN_SIDE, MAX_SIDE = 16, 4096


def check_size(width: object, height: object) -> tuple[int, int]:
    """``width`` and ``height`` as ints in [MIN_SIDE, MAX_SIDE], or an error
    naming them."""
    for name, side in (("width", width), ("height", height)):
        if isinstance(side, bool) or not isinstance(side, numbers.Integral):
            raise TypeError(f"{name}: must be an int (px), got {type(side).__name__}")
        if not MIN_SIDE <= side <= MAX_SIDE:
            raise ValueError(f"{name}: must lie in [{MIN_SIDE}, {MAX_SIDE}] px, got {side}")
    return int(width), int(height)  # type: ignore[call-overload]


def draw_frame(
    poses: np.ndarray,
    kinds: Sequence[str],
    *,
    width: int = 640,
    height: int = 320,
    label: str | None = None,
) -> np.ndarray:
    """An RGB image, shape (height, width, 3), dtype uint8, of the bodies
    ``poses`` (shape (B, 5)) of kinds ``kinds`` (B names: "cart", "pole",
    "debris"), with ``label`` (say, the time) in the top-left corner. Bodies
    with a non-finite pose, or far out of the view, are left out."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 5 or len(kinds) != poses.shape[0]:
        raise ValueError(
            f"poses: expected shape (len(kinds), 5) = ({len(kinds)}, 5), got {poses.shape}"
        )
    width, height = check_size(width, height)
    kinds = list(kinds)
    cart = poses[kinds.index("cart")] if "cart" in kinds else np.zeros(5)
    pole = poses[kinds.index("pole")] if "pole" in kinds else np.array([0, 0, 0, 0, 0.5])
    centre = cart[0] if np.isfinite(cart[0]) else 0.0
    half_length = pole[4] if np.isfinite(pole[4]) and pole[4] > 0 else 0.5
    scale = width / (6.0 * half_length)  # px per m
    ground_px = 0.8 * height

    def to_px(points: np.ndarray) -> list[tuple[float, float]]:
        u = (points[:, 0] - centre) * scale + width / 2
        v = ground_px - points[:, 1] * scale
        return list(zip(u.tolist(), v.tolist(), strict=True))

    image = Image.new("RGB", (width, height), SKY)
    pen = ImageDraw.Draw(image)
    pen.rectangle([0, ground_px, width, height], fill=GROUND)
    # Ticks at multiples of TICK_SPACING, counted from the view's left edge
    # (at most one a pixel: a pole of absurd length has none).
    view = width / scale / 2
    left = (centre - view) / TICK_SPACING
    ticks = 2 * view / TICK_SPACING
    if math.isfinite(left) and ticks < width:
        first = math.ceil(left)
        for j in range(int(ticks) + 1):
            u = ((first + j) * TICK_SPACING - centre) * scale + width / 2
            if u <= width:
                pen.line([(u, ground_px), (u, ground_px + 0.05 * height)], fill=TICK, width=1)
    # Debris first, then the cart, then the pole over it.
    order = sorted(range(len(kinds)), key=lambda i: {"debris": 0, "cart": 1}.get(kinds[i], 2))
    for i in order:
        body = poses[i].copy()
        if not np.all(np.isfinite(body)):
            continue
        body[3:] = np.maximum(body[3:], MIN_SIDE_PX / (2 * scale))
        corners = to_px(_corners(body))
        # Bodies far out of the view (or beyond a float's range) are not drawn.
        if all(abs(u) < FAR_PX and abs(v) < FAR_PX for u, v in corners):
            pen.polygon(corners, fill=COLOURS.get(kinds[i], TEXT))
    if label:
        pen.text((6, 4), label, fill=TEXT)
    return np.asarray(image, dtype=np.uint8)
