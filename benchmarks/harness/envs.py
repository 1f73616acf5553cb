"""Environments of a run, and the wrapper that counts its steps and reports its episodes."""

from __future__ import annotations

from collections.abc import Callable
from numbers import Real
from typing import Any

import gymnasium as gym
import mo_gymnasium as mo_gym
import numpy as np

from harness.spec import ArmSpec

# Per-episode diagnostics beside the reward terms, when the environment's info has them:
# summed scalars, and vectors averaged over the episode's steps (one column per component).
SUMMED_INFO = ("mechanical_energy",)
AVERAGED_INFO = {"tracking_error": ("com", "feet", "joints")}
# What each diagnostic column holds, for the plots: the tracking errors are the env's squared
# distances (both feet summed, all tracked joints summed), not distances.
DIAGNOSTIC_UNITS = {
    "mechanical_energy": "J",
    "tracking_error_com": "squared, m²",
    "tracking_error_feet": "squared, both feet, m²",
    "tracking_error_joints": "squared, all joints, rad²",
}


class StopRequested(Exception):
    """Raised by the step hook before a step when the user asked the grid to stop."""


def make_env(arm: ArmSpec, vector: bool = False, max_episode_steps: int | None = None) -> gym.Env:
    """The arm's training environment, or (``vector``) the multi-objective one it is evaluated on.

    The arm's wrappers are applied in both cases, so evaluation sees what training saw.
    """
    import bh_dyn_env  # noqa: F401  (registers the package's environments in this process)

    env_id = arm.vector_env_id if vector else arm.env_id
    if env_id is None:
        raise ValueError(f"arm {arm.name} has no vector_env_id to be evaluated on")
    kwargs = dict(arm.env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    multi_objective = vector or arm.multi_objective
    env = mo_gym.make(env_id, **kwargs) if multi_objective else gym.make(env_id, **kwargs)
    for wrapper in arm.wrappers:
        env = wrapper.load()(env, **wrapper.kwargs)
    return env


class _Episode:
    """Running sums of the episode in progress."""

    def __init__(self, reward_dim: int | None) -> None:
        self.length = 0
        self.ret = 0.0
        self.vector = None if reward_dim is None else [0.0] * reward_dim
        self.terms: dict[str, float] = {}
        self.sums: dict[str, float] = {}

    def add(self, reward: Any, info: dict[str, Any]) -> None:
        self.length += 1
        step_terms = 0.0
        for key, value in info.items():
            if key.startswith("reward_") and isinstance(value, Real):
                self.terms[key] = self.terms.get(key, 0.0) + float(value)
                step_terms += float(value)
        if self.vector is None:
            self.ret += float(reward)
        else:
            # The single-objective twin's reward for this step: the sum of its reward terms.
            self.ret += step_terms
            self.vector = [total + float(r) for total, r in zip(self.vector, reward, strict=True)]
        for key in SUMMED_INFO:
            if key in info:
                self.sums[key] = self.sums.get(key, 0.0) + float(info[key])
        for key, parts in AVERAGED_INFO.items():
            if key in info:
                for part, value in zip(parts, np.asarray(info[key], dtype=float).tolist(), strict=True):
                    column = f"{key}_{part}"
                    self.sums[column] = self.sums.get(column, 0.0) + value

    def row(self) -> dict[str, Any]:
        row: dict[str, Any] = {"length": self.length, "return": self.ret}
        if self.vector is not None:
            row.update({f"objective_{i}": v for i, v in enumerate(self.vector)})
        row.update(self.terms)
        for key, value in self.sums.items():
            averaged = any(key.startswith(f"{name}_") for name in AVERAGED_INFO)
            row[key] = value / self.length if averaged else value
        return row

    def state(self) -> dict[str, Any]:
        return {"length": self.length, "ret": self.ret, "vector": self.vector, "terms": self.terms, "sums": self.sums}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> _Episode:
        episode = cls(None)
        episode.length, episode.ret, episode.vector = state["length"], state["ret"], state["vector"]
        episode.terms, episode.sums = dict(state["terms"]), dict(state["sums"])
        return episode


class EpisodeRecorder(gym.Wrapper):
    """Counts the learner's steps and reports each episode with its return and reward terms.

    It is the one place where steps are counted, so the episode log adds up to the step count:
    an episode the learner abandons by resetting mid-way (morl-baselines CAPQL at the start of
    every ``train`` call, any learner after a resume) is reported with ``end="cut"``. The
    return of a multi-objective environment's episode is the sum of its ``reward_*`` terms, the
    reward its single-objective twin would have paid, so both kinds of arm share one scale;
    its vector return is reported as ``objective_<i>``.

    Args:
        env: The training environment.
        on_episode: Receives one dict per episode: ``step`` (the step it ended at),
            ``episode``, ``length``, ``end`` (terminated, truncated or cut), ``return``, the
            vector return, the summed ``reward_*`` terms and the diagnostics of ``SUMMED_INFO``
            and ``AVERAGED_INFO``.
        before_step: Called with the step count before each step; may raise
            :class:`StopRequested`, which leaves the step untaken.
    """

    def __init__(
        self,
        env: gym.Env,
        on_episode: Callable[[dict[str, Any]], None],
        before_step: Callable[[int], None] | None = None,
    ) -> None:
        super().__init__(env)
        reward_space = getattr(env.unwrapped, "reward_space", None)
        self._reward_dim = None if reward_space is None else int(reward_space.shape[0])
        self._on_episode = on_episode
        self._before_step = before_step
        self.steps = 0
        self.episodes = 0
        self._episode = _Episode(self._reward_dim)

    def step(self, action):
        if self._before_step is not None:
            self._before_step(self.steps)
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self._episode.add(reward, info)
        if terminated or truncated:
            self._finish("terminated" if terminated else "truncated")
        return observation, reward, terminated, truncated, info

    def reset(self, **kwargs):
        if self._episode.length:
            self._finish("cut")
        return self.env.reset(**kwargs)

    def _finish(self, end: str) -> None:
        row = {"step": self.steps, "episode": self.episodes, "end": end, **self._episode.row()}
        self.episodes += 1
        self._episode = _Episode(self._reward_dim)
        self._on_episode(row)

    def state(self) -> dict[str, Any]:
        """Counts and the episode in progress, for a checkpoint."""
        return {"steps": self.steps, "episodes": self.episodes, "episode": self._episode.state()}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state`; the episode in progress is reported as cut at the next reset."""
        self.steps, self.episodes = int(state["steps"]), int(state["episodes"])
        self._episode = _Episode.from_state(state["episode"])
