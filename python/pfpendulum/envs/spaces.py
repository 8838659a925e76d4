"""What the single and the vector environment share: their options, spaces,
and the conversion of actions to forces (checked, never clipped)."""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from .._core import Scenario

#: The continuous action's default force limit, N: twice CartPole's 10 N (the
#: LQR baseline's largest force is 9.2 N on the analytic plant's default
#: episode, and 33 N over the debris world's, where debris kicks the cart).
DEFAULT_MAX_FORCE = 20.0
#: The discrete actions' force, N, as CartPole-v1's.
DISCRETE_FORCE = 10.0
#: Observations are float64, as the core computes them; their bounds are the
#: largest finite floats (gymnasium warns of infinite bounds).
BIG = float(np.finfo(np.float64).max)

ActionType = Literal["continuous", "discrete"]


@dataclass(frozen=True)
class Options:
    """The environment's options beside the scenario's fields."""

    scenario: Scenario
    action_type: ActionType
    max_force: float
    observation: Literal["state", "angle"]
    fall_angle: float

    @classmethod
    def parse(
        cls,
        action_type: str,
        max_force: float | None,
        observation: str,
        fall_angle: float,
        fields: dict[str, Any],
    ) -> Options:
        if action_type not in ("continuous", "discrete"):
            raise ValueError(
                f"action_type: must be 'continuous' or 'discrete', got {action_type!r}"
            )
        if observation not in ("state", "angle"):
            raise ValueError(f"observation: must be 'state' or 'angle', got {observation!r}")
        if max_force is None:
            max_force = DEFAULT_MAX_FORCE if action_type == "continuous" else DISCRETE_FORCE
        if (
            isinstance(max_force, bool)
            or not isinstance(max_force, int | float)
            or not math.isfinite(max_force)
            or max_force <= 0
        ):
            raise ValueError(f"max_force: must be a finite number > 0 (N), got {max_force!r}")
        return cls(Scenario(**fields), action_type, float(max_force), observation, fall_angle)

    def observation_space(self) -> spaces.Box:
        dim = 4 if self.observation == "state" else 1
        return spaces.Box(-BIG, BIG, shape=(dim,), dtype=np.float64)

    def action_space(self) -> spaces.Space[Any]:
        if self.action_type == "discrete":
            return spaces.Discrete(2)
        return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def forces(self, actions: Any, n: int | None) -> np.ndarray:
        """The forces (N) of ``actions``: one action (``n`` None) or ``n``.
        A wrong shape or type, a non-finite value or one outside the action
        space is a ValueError (TypeError for a type) naming ``action``."""
        name = "action" if n is None else "actions"
        if self.action_type == "discrete":
            if n is None:
                if isinstance(actions, bool | np.bool_):
                    raise TypeError(f"action: must be 0 or 1, got {actions!r}")
                try:
                    a = np.array([operator.index(actions)])
                except TypeError:
                    raise TypeError(
                        f"action: must be an int 0 or 1, got {type(actions).__name__}"
                    ) from None
            else:
                a = np.asarray(actions)
                if a.shape != (n,) or a.dtype.kind not in "iu":
                    raise ValueError(
                        f"actions: expected integers of shape ({n},), got {a.dtype} {a.shape}"
                    )
            if np.any((a != 0) & (a != 1)):
                raise ValueError(f"{name}: must be 0 or 1, got {a.tolist()}")
            return np.where(a == 1, self.max_force, -self.max_force).astype(np.float64)
        shape = (1,) if n is None else (n, 1)
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name}: must be floats of shape {shape}, got {type(actions).__name__}"
            ) from None
        if a.shape != shape:
            raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: must be finite, got {a.ravel().tolist()}")
        if np.any(np.abs(a) > 1.0):
            raise ValueError(
                f"{name}: must lie in [-1, 1] (the force as a fraction of max_force = "
                f"{self.max_force} N; gymnasium.wrappers.ClipAction clips), "
                f"got {a.ravel().tolist()}"
            )
        return a.reshape(-1) * self.max_force
