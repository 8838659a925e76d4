"""The grounds the paper's debris lies on: its patch, and endless fields of the same density.

The paper drops its pieces on a patch the cart can drive out of (Figs 13-14);
the robustness verdicts stand on an endless field of the same density instead
(debris wherever the cart goes), beside the patch, the PhysX presets and the
5 m track (docs/interpretation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

PATCH_WIDTH = 2.0
"""m: the patch's spread, (-1, 1): an endless field of a setting's density has
``debris_count / PATCH_WIDTH`` pieces a metre."""


@dataclass(frozen=True)
class Ground:
    """Where a setting's debris lies, and which engine defaults the world takes."""

    key: str
    title: str
    fields: dict[str, object]
    """Scenario fields; they apply after the interpretation's (the 5 m track
    overrides a variant's unbounded one)."""

    @property
    def endless(self) -> bool:
        return self.fields.get("debris_layout") == "endless"


PATCH = "patch"
ENDLESS = "endless"

GROUNDS: tuple[Ground, ...] = (
    Ground(PATCH, "patch, |x| < 1 m", {"debris_layout": "patch"}),
    Ground(ENDLESS, "endless field", {"debris_layout": "endless"}),
    Ground(
        "endless_physx2",
        "endless, physx2 preset",
        {"debris_layout": "endless", "world_preset": "physx2"},
    ),
    Ground(
        "endless_physx3",
        "endless, physx3 preset",
        {"debris_layout": "endless", "world_preset": "physx3"},
    ),
    Ground(
        "endless_5m",
        "endless, 5 m track",
        {"debris_layout": "endless", "track_half_length": 5.0},
    ),
)
"""The grounds every paper setting runs on. The robustness verdicts stand on
``ENDLESS`` (the cart cannot leave the debris); the patch's stand beside them."""

GROUND = {g.key: g for g in GROUNDS}

VERDICT_GROUNDS = (ENDLESS, PATCH)
"""The grounds whose verdicts the report gives at ``Config.seeds`` seeds."""


def debris_fields(count: int, size: float, ground: Ground) -> dict[str, object]:
    """``count`` pieces of ``size`` m on ``ground``: a patch of them, or the
    endless field of their density (``count / PATCH_WIDTH`` a metre)."""
    out: dict[str, object] = dict(ground.fields)
    if ground.endless:
        out["debris_per_metre"] = count / PATCH_WIDTH
    else:
        out["debris_count"] = count
    if count > 0:
        out["debris_size"] = size
    return out
