"""``DebrisCartPole``: one debris cart-pole as a gymnasium ``Env``.

It is a batch of one of the core's ``EnvBatch`` (without autoreset), so that
it steps exactly as each sub-environment of ``DebrisCartPoleVector`` does.
Seeding: ``reset(seed=s)`` starts episode 0 of seed s, which runs with
``Scenario(seed=s)``; each ``reset()`` without a seed starts the next episode
of that sequence (seed ``episode_seed(s, j)``), and before any seed was given,
the sequence starts from the ``seed`` keyword when it was given, else from a
seed drawn from the environment's ``np_random``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.error import ClosedEnvironmentError, ResetNeeded

from .._draw import draw_frame
from .spaces import (
    Options,
    ReplayCopy,
    check_render_mode,
    check_seed,
    max_episode_steps,
    reset_starts,
    reward_threshold,
    start_error,
)


class DebrisCartPole(ReplayCopy, gymnasium.Env[np.ndarray, Any]):
    """The debris cart-pole: see ``pfpendulum.envs`` for the options. Every
    keyword other than those below is a ``Scenario`` field.

    ``action_type`` "continuous" (a Box of shape (1,) in [-1, 1], the force a
    fraction of ``max_force``, default 20 N; an action beyond [-1, 1] is
    clipped to it) or "discrete" (0: -10 N, 1:
    +10 N); ``observation`` "state", "angle" or "measurement" (``[p̃, φ̃]``, with the
    scenario's ``position_noise`` and ``sensor_noise``: a partially observed
    cart-pole); ``fall_angle`` in (0, π/2]
    rad; ``render_mode`` None or "rgb_array" (``render()`` then returns an
    image, shape (320, 640, 3), uint8)."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012
    _spec: EnvSpec | None = None

    def __init__(
        self,
        *,
        action_type: str = "continuous",
        max_force: float | None = None,
        observation: str = "state",
        fall_angle: float = math.pi / 2,
        render_mode: str | None = None,
        **fields: Any,
    ) -> None:
        check_render_mode(render_mode)
        self._init_kwargs = {
            "action_type": action_type,
            "max_force": max_force,
            "observation": observation,
            "fall_angle": fall_angle,
            "render_mode": render_mode,
            **fields,
        }
        self.options = Options.parse(action_type, max_force, observation, fall_angle, fields)
        self.render_mode = render_mode
        self.observation_space = self.options.observation_space()
        self.action_space = self.options.action_space()
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.options.scenario.dt}
        self._batch = self.options.batch(1, autoreset=False, threads=1, single=True)
        self._seeded = False
        self._closed = False

    @property
    def spec(self) -> EnvSpec | None:  # type: ignore[override]
        """The spec ``gymnasium.make`` gave, with ``max_episode_steps`` the
        steps of the duration in force (duration / dt: 1000 by default) and
        ``reward_threshold`` 95 % of them (CartPole-v1's 475 of 500). The
        environment truncates its episodes itself, so ``make`` adds no
        TimeLimit that could cut a longer one short."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None:
            steps = max_episode_steps(self.options.scenario)
            value = dataclasses.replace(
                value, max_episode_steps=steps, reward_threshold=reward_threshold(steps)
            )
        self._spec = value

    def _check_open(self, method: str) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{method}: the environment is closed")

    @property
    def scenario(self):
        """The scenario the episodes run (its seed that of episode 0)."""
        return self.options.scenario

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self._check_open("reset")
        if seed is not None:
            seed = check_seed(seed)
        starts = reset_starts(options, 1)
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = self.options.starting_seed(self.np_random)
        try:
            obs = self._batch.reset(None if seed is None else [seed], starts)
        except ValueError as e:
            raise start_error(e) from None
        self._seeded = True
        return obs[0], self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._check_open("step")
        if not self._seeded:
            raise ResetNeeded("step: call reset() before step()")
        obs, reward, terminated, truncated = self._batch.step(action)
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info()

    def _info(self) -> dict[str, Any]:
        time, end_reason, contacts, seed = self._batch.info(0)
        # A numpy uint64: half of all seeds exceed int64, which gymnasium's
        # sync and async vector envs store a Python int's info in.
        info: dict[str, Any] = {"time": time, "debris_contacts": contacts, "seed": np.uint64(seed)}
        if end_reason is not None:
            info["end_reason"] = end_reason
        return info

    def poses(self) -> tuple[np.ndarray, list[str]]:
        """Every body's pose, shape (B, 5), and the bodies' kinds."""
        return self._batch.poses(0), self._batch.body_kinds(0)

    def close(self) -> None:
        """Final: ``reset``, ``step`` and ``render`` then raise
        ``gymnasium.error.ClosedEnvironmentError``. Closing again does nothing."""
        self._closed = True
        super().close()

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        self._check_open("render")
        if self.render_mode != "rgb_array":
            return None
        poses, kinds = self.poses()
        return draw_frame(poses, kinds, label=f"t = {self._batch.info(0)[0]:.2f} s")
