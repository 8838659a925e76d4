"""Gymnasium environments of the debris cart-pole (``pip install 'pfpendulum[gym]'``).

Importing this module registers two ids with gymnasium (>= 1.0):

- ``"pfpendulum/DebrisCartPole-v0"``: a continuous force, the action a Box of
  shape (1,) in [-1, 1] times ``max_force`` (default 20 N). An action beyond
  the bounds is clipped to them (a Gaussian policy needs no ``ClipAction``),
  a NaN or infinite one is a ValueError naming ``action``, and the vector
  env takes its actions as (N, 1) or (N,);
- ``"pfpendulum/DebrisCartPoleDiscrete-v0"``: two actions, 0 pushes with
  -10 N and 1 with +10 N, as CartPole-v1.

``gymnasium.make("pfpendulum.envs:pfpendulum/DebrisCartPole-v0")`` imports this
module itself. (There is no plugin entry point: gymnasium 1.x loads none; its
``registration.py`` has no ``load_plugin_envs`` any more, and the module
prefix above is its way of registering on demand.) Both ids have a vector entry point,
``DebrisCartPoleVector``, which steps every sub-environment in one call into
Rust across cores: ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")``.

Every ``Scenario`` field is a keyword of ``make`` (``plant``,
``debris_layout``, ``world_preset``, ``sensor_noise``, ``duration``, ...; the
scenario's ``controller`` fields are unused), besides ``observation``
("state": ``[p, ṗ, φ, φ̇]``; "angle": the sensor's φ alone, the paper's
setting; or "measurement": ``[p̃, φ̃]``, the position and angle sensors'
readings with the scenario's ``position_noise`` and ``sensor_noise``, a
partially observed cart-pole), ``fall_angle`` (rad; default π/2, CartPole's is 12°),
``max_force`` and ``render_mode`` ("rgb_array").

Each episode starts upright at rest with each component of ``[p, ṗ, φ, φ̇]``
drawn uniformly in ±0.05 from the episode's seed, as gymnasium's CartPole
starts (``spaces.ENV_START``: ``initial_angle=0.0``,
``initial_spread=(0.05,) * 4``; pass either keyword to change it, and
``initial_spread=(0, 0, 0, 0)`` for a fixed start). ``reset(options=...)``
takes one key, ``"initial_state"``: ``[p, ṗ, φ, φ̇]`` (for the vector env,
one for all or one a sub-environment, shape (N, 4)) where the new episode
starts exactly; any other key is a ValueError naming ``options``.

Both environments pickle and deep-copy (for multiprocessing and
checkpoints): the copy rebuilds itself from its keywords and replays each
sub-environment's episode under way from its seed, start and forces, so it
resumes bit for bit; the replay costs at most an episode's steps (an
episode past 100 000 steps cannot be copied until it ends).

The reward is +1 for every
step, the last one included; an episode terminates when the pole falls past
``fall_angle`` or the cart leaves the track (or an absurd force diverges the
plant: the episode then ends on its last finite state, which is the
observation), and is truncated at the scenario's duration.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as e:  # pragma: no cover - depends on the installation
    raise ImportError(
        "pfpendulum.envs needs gymnasium >= 1.0: pip install 'pfpendulum[gym]'"
    ) from e

from .cartpole import DebrisCartPole
from .vector import DebrisCartPoleVector

__all__ = ["IDS", "DebrisCartPole", "DebrisCartPoleVector"]

#: The registered ids and the action type each one has.
IDS = {
    "pfpendulum/DebrisCartPole-v0": "continuous",
    "pfpendulum/DebrisCartPoleDiscrete-v0": "discrete",
}


def _register() -> None:
    for env_id, action_type in IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="pfpendulum.envs.cartpole:DebrisCartPole",
            vector_entry_point="pfpendulum.envs.vector:DebrisCartPoleVector",
            kwargs={"action_type": action_type},
        )


_register()
