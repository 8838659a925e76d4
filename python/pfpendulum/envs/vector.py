"""``DebrisCartPoleVector``: N debris cart-poles as a gymnasium ``VectorEnv``,
stepped in one call into Rust across cores (the core's ``EnvBatch``, the GIL
released).

Autoreset is gymnasium's default next-step mode, or its same-step mode with
``autoreset_mode=AutoresetMode.SAME_STEP`` (a keyword of ``make_vec``, which
hands a vector entry point its kwargs; ``metadata["autoreset_mode"]`` says
which is in force). Next-step: the step after a sub-environment's episode
ends starts its next episode, ignores its action, and returns the new first
observation with reward 0, neither terminated nor truncated. Same-step: the
step that ends an episode returns its reward, terminated and truncated with
the next episode's first observation, and the ended episode's last
observation and info as ``info["final_obs"]`` and ``info["final_info"]``.

``info`` holds, as gymnasium's sync and async vector envs give it, the
single environment's keys as arrays with their ``_key`` masks: ``time``
(s), ``debris_contacts``, ``seed`` (uint64) and, where an episode ended,
``end_reason`` (an object array, None elsewhere). All of it is computed in
the core, in the same call as the step. Sub-environment
i of ``reset(seed=s)`` runs the episodes of seed s + i (mod 2**64), bit for
bit those of a ``DebrisCartPole`` reset with seed s + i and then reset without
a seed at each end. The first ``reset()`` without a seed starts from the
``seed`` keyword when it was given, else from a seed drawn from
``np_random``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ClosedEnvironmentError, ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._draw import draw_frame
from .spaces import (
    SEEDS,
    Options,
    ReplayCopy,
    check_render_mode,
    check_seed,
    reset_starts,
    start_error,
)

#: The autoreset modes, and the core's names of them.
MODES = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step"}


class DebrisCartPoleVector(ReplayCopy, VectorEnv):
    """``num_envs`` debris cart-poles; the options as ``DebrisCartPole``'s,
    and ``threads`` (None: one per core; 1: the calling thread alone).
    ``render_mode`` "rgb_array" renders every sub-environment."""

    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 50,
    }

    def __init__(
        self,
        num_envs: int,
        *,
        action_type: str = "continuous",
        max_force: float | None = None,
        observation: str = "state",
        fall_angle: float = math.pi / 2,
        render_mode: str | None = None,
        threads: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **fields: Any,
    ) -> None:
        check_render_mode(render_mode)
        self._init_kwargs = {
            "num_envs": num_envs,
            "action_type": action_type,
            "max_force": max_force,
            "observation": observation,
            "fall_angle": fall_angle,
            "render_mode": render_mode,
            "threads": threads,
            "autoreset_mode": autoreset_mode,
            **fields,
        }
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                "autoreset_mode: must be AutoresetMode.NEXT_STEP or SAME_STEP, "
                f"got {autoreset_mode!r}"
            ) from None
        if mode not in MODES:
            raise ValueError(f"autoreset_mode: {mode} is not supported (NEXT_STEP or SAME_STEP)")
        self.options = Options.parse(action_type, max_force, observation, fall_angle, fields)
        self._batch = self.options.batch(
            num_envs, autoreset=True, threads=threads, autoreset_mode=MODES[mode]
        )
        self.num_envs = len(self._batch)
        self.render_mode = render_mode
        self.metadata = {
            **self.metadata,
            "render_fps": 1.0 / self.options.scenario.dt,
            "autoreset_mode": mode,
        }
        self.single_observation_space = self.options.observation_space()
        self.single_action_space = self.options.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seeded = False
        self._closed = False

    def _check_open(self, method: str) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{method}: the environment is closed")

    def close_extras(self, **kwargs: Any) -> None:
        """``close()`` is final: ``reset``, ``step`` and ``render`` then raise
        ``gymnasium.error.ClosedEnvironmentError``."""
        self._closed = True

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self._check_open("reset")
        if seed is None or isinstance(seed, bool | numbers.Integral):
            seed = None if seed is None else check_seed(seed)
            seeds = None
        elif isinstance(seed, Sequence) and not isinstance(seed, str | bytes):
            seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            seed = None
        else:
            raise TypeError(
                f"seed: must be an int or a sequence of ints, got {type(seed).__name__}"
            )
        starts = reset_starts(options, self.num_envs)
        super().reset(seed=seed)
        if not (seed is None and seeds is None and self._seeded) and seeds is None:
            if seed is None:
                seed = self.options.starting_seed(self.np_random)
            seeds = [(seed + i) % SEEDS for i in range(self.num_envs)]
        try:
            obs = self._batch.reset(seeds, starts)
        except ValueError as e:
            raise start_error(e) from None
        self._seeded = True
        return obs, self._infos()

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self._check_open("step")
        if not self._seeded:
            raise ResetNeeded("step: call reset() before step()")
        obs, rewards, terminated, truncated = self._batch.step(actions)
        info = self._infos()
        if self.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP:
            ended, final_obs, final_info = self._batch.finals()
            if ended.any():
                # As gymnasium's _add_info: an object array of the ended
                # episodes' last observations, their infos masked to them.
                boxed = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(ended):  # the ended ones only
                    boxed[i] = final_obs[i]
                info["final_obs"], info["_final_obs"] = boxed, ended.copy()
                info["final_info"] = final_info
                info["_final_info"] = ended.copy()
        return obs, rewards, terminated, truncated, info

    def _infos(self) -> dict[str, Any]:
        return self._batch.info_dict()

    def render(self) -> tuple[np.ndarray, ...] | None:
        self._check_open("render")
        if self.render_mode != "rgb_array":
            return None
        return tuple(
            draw_frame(
                self._batch.poses(i),
                self._batch.body_kinds(i),
                label=f"t = {self._batch.info(i)[0]:.2f} s",
            )
            for i in range(self.num_envs)
        )
