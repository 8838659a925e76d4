"""What the single and the vector environment share: their options and
spaces. (Actions become forces in the core's ``EnvBatch``: a continuous one
is clipped to the action space's [-1, 1], as gymnasium's ``ClipAction``
would, and a NaN or infinite one is a ValueError naming ``action``.)"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from .._core import EnvBatch, Scenario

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

#: Seeds are the core's u64.
SEEDS = 2**64


def check_seed(seed: Any, argument: str = "seed") -> int:
    """``seed`` as an int in [0, 2**64), or an error naming ``argument``
    (before anything is reseeded)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"{argument}: must be an int in [0, 2**64), got {type(seed).__name__}")
    if not 0 <= seed < SEEDS:
        raise ValueError(f"{argument}: must be an int in [0, 2**64), got {seed}")
    return int(seed)


#: The environments' start, unless the keywords say otherwise: upright at
#: rest, each component of ``[p, ṗ, φ, φ̇]`` drawn uniformly in ±0.05 per
#: episode from the episode's seed (``Scenario.initial_spread``, its own
#: stream), as gymnasium's CartPole draws its start. ``Scenario``'s own
#: default is the paper's fixed start (0.1 rad), which the reproduction keeps.
ENV_START: dict[str, Any] = {"initial_angle": 0.0, "initial_spread": (0.05, 0.05, 0.05, 0.05)}

#: The keys ``reset(options=...)`` takes.
RESET_OPTIONS = ("initial_state",)


def reset_starts(options: Any, num_envs: int) -> np.ndarray | None:
    """The starts, shape (num_envs, 4), that ``reset(options=...)`` asks for:
    None without ``"initial_state"``, which is one ``[p, ṗ, φ, φ̇]`` for every
    sub-environment or one a sub-environment. Unknown keys and bad values are
    errors naming ``options``."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise TypeError(f"options: must be a dict or None, got {type(options).__name__}")
    unknown = sorted(map(str, set(options) - set(RESET_OPTIONS)))
    if unknown:
        raise ValueError(
            f"options: unknown key(s) {', '.join(map(repr, unknown))}; "
            f"the keys are {', '.join(map(repr, RESET_OPTIONS))}"
        )
    if "initial_state" not in options:
        return None
    name = "options['initial_state']"
    value = options["initial_state"]
    if isinstance(value, bool | str | bytes) or value is None:
        raise TypeError(f"{name}: must be 4 numbers [p, ṗ, φ, φ̇], got {type(value).__name__}")
    try:
        x = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name}: must be 4 numbers [p, ṗ, φ, φ̇] ({e})") from None
    if x.shape == (4,):
        x = np.broadcast_to(x, (num_envs, 4))
    if x.shape != (num_envs, 4):
        raise ValueError(f"{name}: expected shape (4,) or ({num_envs}, 4), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: must be finite, got {x.tolist()}")
    return np.ascontiguousarray(x)


def start_error(e: ValueError) -> ValueError:
    """The core's error for a bad start (``starts[i]: ...``), named as the
    option the user gave."""
    text = str(e)
    if text.startswith("starts["):
        text = "options['initial_state']" + text[text.index("]") + 1 :]
    return ValueError(text)


#: ``reward_threshold`` is this fraction of an episode's steps (CartPole-v1:
#: 475 of 500).
REWARD_FRACTION = 0.95


def max_episode_steps(scenario: Scenario) -> int:
    """The control steps of ``scenario``'s full episode: duration / dt."""
    return round(scenario.duration / scenario.dt)


def reward_threshold(steps: int) -> float:
    """The return counted as solving an episode of ``steps`` steps: the reward
    is 1 a step, so holding the pole for ``REWARD_FRACTION`` of them."""
    return REWARD_FRACTION * steps


def check_render_mode(render_mode: Any) -> None:
    """None or "rgb_array", or an error naming ``render_mode`` that says how to
    get a window ("human")."""
    if render_mode == "human":
        raise ValueError(
            "render_mode: 'human' is not drawn by the environment itself; use "
            "gymnasium.make(id, render_mode='human') (gymnasium's HumanRendering over "
            "'rgb_array', which needs pygame) or render_mode='rgb_array' and show the "
            "frames with matplotlib"
        )
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")


#: The observation modes and their sizes: the true state [p, p_dot, phi,
#: phi_dot], the sensor's angle, or the measurement [p_measured, phi_measured].
OBSERVATION_DIMS = {"state": 4, "angle": 1, "measurement": 2}


@dataclass(frozen=True)
class Options:
    """The environment's options beside the scenario's fields."""

    scenario: Scenario
    action_type: ActionType
    max_force: float
    observation: Literal["state", "angle", "measurement"]
    fall_angle: float
    #: The seed keyword, if one was given: the first reset() without a seed
    #: starts from it.
    first_seed: int | None = None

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
        if observation not in OBSERVATION_DIMS:
            raise ValueError(
                f"observation: must be 'state', 'angle' or 'measurement', got {observation!r}"
            )
        if max_force is None:
            max_force = DEFAULT_MAX_FORCE if action_type == "continuous" else DISCRETE_FORCE
        if isinstance(max_force, bool) or not isinstance(max_force, numbers.Real):
            raise TypeError(f"max_force: must be a number (N), got {type(max_force).__name__}")
        if not math.isfinite(max_force) or max_force <= 0:
            raise ValueError(f"max_force: must be a finite number > 0 (N), got {max_force!r}")
        scenario = Scenario(**{**ENV_START, **fields})
        first_seed = scenario.seed if "seed" in fields else None
        return cls(scenario, action_type, float(max_force), observation, fall_angle, first_seed)

    def starting_seed(self, np_random: np.random.Generator) -> int:
        """The seed of a first reset() without one: the seed keyword, else a
        draw from the environment's ``np_random``."""
        if self.first_seed is not None:
            return self.first_seed
        return int(np_random.integers(0, 2**63))

    def batch(self, num_envs: int, **kwargs: Any) -> EnvBatch:
        """The core's batch of ``num_envs`` of these environments."""
        return EnvBatch(
            self.scenario,
            num_envs,
            action_type=self.action_type,
            max_force=self.max_force,
            fall_angle=self.fall_angle,
            observation=self.observation,
            **kwargs,
        )

    def observation_space(self) -> spaces.Box:
        dim = OBSERVATION_DIMS[self.observation]
        return spaces.Box(-BIG, BIG, shape=(dim,), dtype=np.float64)

    def action_space(self) -> spaces.Space[Any]:
        if self.action_type == "discrete":
            return spaces.Discrete(2)
        return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


class ReplayCopy:
    """Pickling and deep copies of an environment (single or vector): the copy
    is built again from the keywords it was made with (``_init_kwargs``), and
    the core (``EnvBatch.restore``) replays each sub-environment's episode
    under way from its seed, start and forces, so that it resumes bit for bit;
    the generator, the spec and the reset and closed flags come along. An
    episode past 100 000 steps cannot be copied until it ends (a ValueError
    naming ``copy``): the core keeps no more of its forces."""

    def __getstate__(self) -> dict[str, Any]:
        try:
            batch = self._batch.snapshot()  # type: ignore[attr-defined]
        except ValueError as e:
            # An episode past the core's replay cap (100 000 steps).
            raise ValueError(f"copy: {e}") from None
        return {
            "kwargs": self._init_kwargs,  # type: ignore[attr-defined]
            "batch": batch,
            "np_random": self._np_random,  # type: ignore[attr-defined]
            "np_random_seed": self._np_random_seed,  # type: ignore[attr-defined]
            "seeded": self._seeded,  # type: ignore[attr-defined]
            "closed": self._closed,  # type: ignore[attr-defined]
            "spec": getattr(self, "_spec", None),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
        self._batch.restore(state["batch"])  # type: ignore[attr-defined]
        self._np_random = state["np_random"]
        self._np_random_seed = state["np_random_seed"]
        self._seeded, self._closed = state["seeded"], state["closed"]
        if state["spec"] is not None:
            self._spec = state["spec"]
