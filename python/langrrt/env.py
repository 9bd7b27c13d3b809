"""A Gymnasium environment over the world: follow the episode's command.

Observation: ``{"image": (64, 64, 3) uint8, "proprio": (2,) float32, "mission": str}`` (the
egocentric view and proprioception the networks see, and the command). Action: four numbers in
[-1, 1]: forward and lateral (times the step size, clipped to it), turn (times the largest turn),
and the gripper (below -1/3 open, above 1/3 close, else keep). Reward 1 and ``terminated`` when the
oracle is satisfied by the states so far; ``truncated`` after ``max_steps``. An invalid move changes
nothing. ``render_mode="rgb_array"`` gives the full-map render.

Registered as ``langrrt/Command-v0``::

    env = gymnasium.make("langrrt/Command-v0", split="test-2")
"""

from __future__ import annotations

import math
import string

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core
from .episodes.scenario import EPISODE_SPLITS, generate_episode

_C = _core.constants()
MISSION_CHARSET = string.ascii_lowercase + string.digits + " .,'"


class CommandEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, split: str = "train", max_steps: int = 200, render_mode: str | None = None,
                 observation_size: int = 64, px_per_m: float = 60.0):
        if split not in EPISODE_SPLITS:
            raise ValueError(f"split: unknown split {split!r} (expected one of {', '.join(EPISODE_SPLITS)})")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.split, self.max_steps, self.render_mode = split, max_steps, render_mode
        self.size, self.px_per_m = observation_size, px_per_m
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (observation_size, observation_size, 3), np.uint8),
            "proprio": spaces.Box(0.0, 1.0, (2,), np.float32),
            "mission": spaces.Text(max_length=512, charset=MISSION_CHARSET),
        })
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.episode: dict | None = None

    def _obs(self) -> dict:
        return {"image": self.world.observe(self.state, size=self.size),
                "proprio": np.clip(self.world.proprio(self.state), 0.0, 1.0).astype(np.float32),
                "mission": self.episode["command"]}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "episode" in options:
            self.episode = options["episode"]
        else:
            index = int(self.np_random.integers(0, 2**31 - 1))
            self.episode = generate_episode(self.split, 0, index)
        self.world = _core.World(self.episode["map"])
        self.state = self.world.initial_state()
        self.oracle = _core.Oracle(self.world, self.episode["tree"])
        self.progress = self.oracle.start(self.state)
        self.steps = 0
        return self._obs(), {"tree": self.episode["tree"], "satisfied": self.progress.satisfied}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        fwd, lat = a[0] * _C["max_step"], a[1] * _C["max_step"]
        norm = math.hypot(fwd, lat)
        if norm > _C["max_step"]:
            fwd, lat = fwd * _C["max_step"] / norm, lat * _C["max_step"] / norm
        gripper = "open" if a[3] < -1 / 3 else "close" if a[3] > 1 / 3 else "keep"
        nxt = self.world.extend(self.state, (fwd, lat, a[2] * _C["max_turn"], gripper))
        valid = nxt is not None
        if valid:
            self.state = nxt
            self.progress = self.oracle.advance(self.progress, self.state)
        self.steps += 1
        terminated = bool(self.progress.satisfied)
        truncated = not terminated and self.steps >= self.max_steps
        info = {"valid_move": valid, "clause": self.progress.clause, "satisfied": terminated}
        return self._obs(), 1.0 if terminated else 0.0, terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render_map(self.state, self.px_per_m)
        return None


def register() -> None:
    if "langrrt/Command-v0" not in gym.registry:
        gym.register(id="langrrt/Command-v0", entry_point="langrrt.env:CommandEnv")


register()
