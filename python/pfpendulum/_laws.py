"""The laws: a controller under a named interpretation of the paper, once each.

Saito & Kobayashi (WCECS 2013) leave open the sign of f in eqs (6) and (9),
the units of f1, the plant's damping and the track (DESIGN.md, "What the paper
leaves open"). An *interpretation* is a named set of ``Scenario`` fields that
settles them (docs/interpretation.md): ``literal`` is Scenario's defaults, the
*variants* are the fixes under which a law holds the pole. A *law* is a
controller under one interpretation. Its name is the one spelling every part
of the package keys on (the reproduction's cells, ``pfpendulum sweep --law``,
the grid's ``law`` column); its label is how the report and the figures show it.

Nothing here changes a law silently: a variant is a named law beside the
literal one, and both stay runnable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

LITERAL = "literal"
PF_VARIANT = "pf variant"
EOM_VARIANT = "eom variant"
FIXED_PLANT = "fixed plant"
LQR_BASELINE = "lqr baseline"

FIXES: Mapping[str, Mapping[str, object]] = MappingProxyType(
    {
        # interpretation.md, "pf variant, unbounded track": the three named fixes
        # under which the pf law holds the pole (the last two change the plant).
        "sign flip": {"force_sign": "flipped"},
        "hinge damping": {"hinge_damping": 0.2},
        "unbounded track": {"track_half_length": 1e6},
    }
)
"""Each named fix of docs/interpretation.md: the Scenario fields it sets."""

INTERPRETATIONS: Mapping[str, Mapping[str, object]] = MappingProxyType(
    {
        # Scenario's defaults: p = l sin(phi), |phi| into f1 and the filter, the
        # paper's sign, f1 in newtons, no hinge damping, a 5 m half-track.
        LITERAL: {},
        PF_VARIANT: {k: v for fix in FIXES.values() for k, v in fix.items()},
        # interpretation.md, eom with force_scale 10 (50.7 N/rad > 32.3 N/rad),
        # flipped, with the same two plant fixes as the pf variant.
        EOM_VARIANT: {
            **FIXES["sign flip"],
            "force_scale": 10.0,
            **FIXES["hinge damping"],
            **FIXES["unbounded track"],
        },
        # The pf variant's two plant changes without a law change.
        FIXED_PLANT: {**FIXES["hinge damping"], **FIXES["unbounded track"]},
        # The full-state LQR on the fixed plant: the baseline each of the paper's
        # settings is shown beside.
        LQR_BASELINE: {
            "controller": "lqr",
            **FIXES["hinge damping"],
            **FIXES["unbounded track"],
        },
    }
)
"""Each named interpretation: the Scenario fields it sets over the defaults."""


@dataclass(frozen=True)
class Law:
    """A controller under a named interpretation."""

    name: str
    """The law's one spelling: a key of ``LAWS``, ``pfpendulum sweep --law NAME``."""
    controller: str
    """The Scenario's controller (``CONTROLLERS``)."""
    interpretation: str
    """A key of ``INTERPRETATIONS``."""
    label: str
    """How the report and its figures name it."""
    estimator: tuple[tuple[str, object], ...] = ()
    """The Scenario's estimator fields (``estimator`` and its settings), as
    pairs: what the controller reads (none: the true state, or the paper's
    sensed angle for the eom and pf laws)."""

    def __post_init__(self) -> None:
        if self.interpretation not in INTERPRETATIONS:
            raise ValueError(
                f"interpretation: unknown interpretation {self.interpretation!r}; valid "
                f"names are {', '.join(INTERPRETATIONS)}"
            )

    @property
    def fields(self) -> dict[str, object]:
        """The Scenario fields it sets: its controller and its interpretation's."""
        return {
            "controller": self.controller,
            **INTERPRETATIONS[self.interpretation],
            **dict(self.estimator),
        }


HIT_JUMPS: Mapping[str, object] = MappingProxyType(
    {"estimator_jump_probability": 0.26, "estimator_jump_std": (0.12, 0.26)}
)
"""The bootstrap estimator's jump component that models a debris hit (the
``lqr-bootstrap-jumps`` law): a jump in p_dot and phi_dot of these standard
deviations (m/s, rad/s) with this probability a control step. Calibrated on
the disturbance, not on any filter's results: under the true-state LQR over
the endless field of 5 mm pieces (11 a metre, seeds 0-9), the steps whose
one-step model error in phi_dot exceeds 4 standard deviations of the process
noise are the hits; their share is the probability and the RMS of their
errors the standard deviations (``pfpendulum.paper.experiments.calibrate_hit_jumps()``
returns them; tests/test_loop.py checks them)."""


LAWS: Mapping[str, Law] = MappingProxyType(
    {
        law.name: law
        for law in (
            Law("eom", "eom", LITERAL, "eom (literal)"),
            Law("pf", "pf", LITERAL, "pf (literal)"),
            Law("eom-variant", "eom", EOM_VARIANT, EOM_VARIANT),
            Law("pf-variant", "pf", PF_VARIANT, PF_VARIANT),
            # The LQR runs on the fixed plant only: on the literal 5 m track it adds
            # nothing but off-track ends.
            Law("lqr", "lqr", LQR_BASELINE, "lqr (fixed plant)"),
            # The same LQR on the fixed plant reading an estimate from the noisy
            # sensors (output feedback): LQG, and the LQR on the bootstrap
            # filter, Gaussian and with the hit's jumps (docs/interpretation.md,
            # "The filters in the loop").
            Law("lqg", "lqr", LQR_BASELINE, "LQG (Kalman)", (("estimator", "kalman"),)),
            Law(
                "lqr-bootstrap",
                "lqr",
                LQR_BASELINE,
                "LQR on the bootstrap filter",
                (("estimator", "bootstrap"),),
            ),
            Law(
                "lqr-bootstrap-jumps",
                "lqr",
                LQR_BASELINE,
                "LQR on the bootstrap filter with jumps",
                (("estimator", "bootstrap"), *HIT_JUMPS.items()),
            ),
        )
    }
)
"""Every law, by name: the literal eom and pf laws (Scenario's defaults), their
named variants, the LQR baseline on the fixed plant, and that LQR on an
estimate (LQG and the bootstrap filter's; they need sensor noise:
docs/interpretation.md)."""


def law(name: object) -> Law:
    """The law called ``name``; a ValueError naming ``law`` lists the valid names."""
    if not isinstance(name, str):
        raise TypeError(f"law: must be a law's name (str), got {type(name).__name__}")
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f"law: unknown law {name!r}; valid names are {', '.join(LAWS)}") from None


def literal(controller: str) -> Law:
    """The literal law of ``controller`` (eom or pf): Scenario's defaults."""
    found = [w for w in LAWS.values() if w.controller == controller and w.interpretation == LITERAL]
    if not found:
        raise ValueError(f"controller: no literal law of {controller!r}")
    return found[0]
