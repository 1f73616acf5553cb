"""The algorithms as their libraries ship them, trained in chunks on one step counter.

SB3's ``learn`` runs each chunk with ``reset_num_timesteps=False`` and morl-baselines CAPQL's
``train`` with ``reset_num_timesteps=False``, so ``learning_starts`` counts from the run's first
step, never from a chunk's (the paper's scripts restart the counter, so their SAC never trains).
Losses are read from where each library reports them: SB3's logger, and the ``wandb.log`` calls
of CAPQL's update, which are pointed at this run's logger while CAPQL trains.
"""

from __future__ import annotations

import pickle
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise

from harness.config import parse_coefficient
from harness.envs import StopRequested
from harness.spec import ArmSpec

# morl-baselines CAPQL reports its losses every 100 steps; the SB3 arms are sampled alike.
LOSS_INTERVAL = 100
LossSink = Callable[[int, Mapping[str, float]], None]
SB3_ALGORITHMS = {"sac": SAC, "td3": TD3}


class Trainer(ABC):
    """One arm's learner on its (recorder-wrapped) environment."""

    loss_names: tuple[str, ...]

    @property
    @abstractmethod
    def steps(self) -> int:
        """Environment steps taken so far."""

    @property
    @abstractmethod
    def model(self) -> Any:
        """The library's object: an SB3 model or a morl-baselines agent."""

    @abstractmethod
    def learn(self, steps: int) -> None:
        """Train ``steps`` more steps; on :class:`StopRequested` the state is consistent at :attr:`steps`."""

    @abstractmethod
    def save(self, directory: Path) -> dict[str, Any]:
        """Write a checkpoint (networks, optimisers, replay buffer) and return what else it needs."""

    @abstractmethod
    def load(self, directory: Path, state: Mapping[str, Any], seed: int) -> None:
        """Continue from :meth:`save`'s checkpoint, with the random streams reseeded by ``seed``."""


def capped_buffer(size: int, total_steps: int) -> int:
    """A replay buffer no larger than the run: a larger one would never fill, and costs memory and disk."""
    return min(int(size), int(total_steps))


def grow_sb3_buffer(buffer: Any, size: int) -> None:
    """Give an SB3 replay buffer room for ``size`` transitions, keeping every one it holds.

    A run resumed with more chunks has a larger cap (``capped_buffer``) than its checkpoint's
    buffer; left as loaded, the buffer would drop transitions that a run of the new length keeps.
    """
    if buffer.buffer_size >= size:
        return
    if buffer.optimize_memory_usage:
        raise ValueError("cannot grow a replay buffer with optimize_memory_usage: its next observations are shared")
    count = buffer.buffer_size if buffer.full else buffer.pos
    oldest_first = np.roll(np.arange(count), -buffer.pos) if buffer.full else np.arange(count)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        old = getattr(buffer, name)
        grown = np.zeros((size, *old.shape[1:]), dtype=old.dtype)
        grown[:count] = old[oldest_first]
        setattr(buffer, name, grown)
    buffer.buffer_size, buffer.pos, buffer.full = size, count, False


def grow_capql_memory(memory: Any, size: int) -> None:
    """Give CAPQL's replay memory (a list used as a ring) room for ``size`` transitions, oldest first,
    as :func:`grow_sb3_buffer` does."""
    if memory.capacity >= size:
        return
    if len(memory.buffer) == memory.capacity:
        memory.buffer = memory.buffer[memory.position :] + memory.buffer[: memory.position]
    memory.capacity, memory.position = size, len(memory.buffer)


class SB3Trainer(Trainer):
    """Stable-Baselines3 SAC or TD3 with the arm's hyperparameters."""

    def __init__(self, arm: ArmSpec, env: gym.Env, seed: int, on_losses: LossSink, total_steps: int) -> None:
        self._algorithm = SB3_ALGORITHMS[arm.algo]
        self._env = env
        self.loss_names = self.loss_names_for(arm.algo)
        self._callback = _LossSampler(on_losses, self.loss_names)
        self._model = self._algorithm(
            "MlpPolicy", env, seed=seed, device="cpu", verbose=0, **sb3_kwargs(arm, env, total_steps)
        )
        self._model.set_logger(_silent_logger())

    @staticmethod
    def loss_names_for(algo: str) -> tuple[str, ...]:
        return (
            ("actor_loss", "critic_loss", "ent_coef", "ent_coef_loss")
            if algo == "sac"
            else ("actor_loss", "critic_loss")
        )

    @property
    def steps(self) -> int:
        return int(self._model.num_timesteps)

    @property
    def model(self) -> Any:
        return self._model

    def learn(self, steps: int) -> None:
        # log_interval=None: SB3 never dumps (and so never clears) its logger's values, which
        # the loss sampler reads; StopRequested leaves num_timesteps at the last step taken.
        self._model.learn(
            steps, callback=self._callback, reset_num_timesteps=False, log_interval=None, progress_bar=False
        )

    def save(self, directory: Path) -> dict[str, Any]:
        self._model.save(directory / "model.zip")
        self._model.save_replay_buffer(directory / "replay_buffer.pkl")
        return {"losses": _reported_losses(self._model.logger, self.loss_names)}

    def load(self, directory: Path, state: Mapping[str, Any], seed: int) -> None:
        size = self._model.buffer_size  # this run's cap, larger than the checkpoint's if chunks were added
        self._model = self._algorithm.load(directory / "model.zip", env=self._env, device="cpu")
        self._model.set_logger(_silent_logger())
        # The losses of the last update before the checkpoint: a resumed step sampled before this session's first
        # update (a stop at step 599, a resume at 600) logs them, as an unbroken run would; it had logged none.
        losses = state.get("losses", {})
        self._model.logger.name_to_value.update({_sb3_key(name): value for name, value in losses.items()})
        self._model.load_replay_buffer(directory / "replay_buffer.pkl")
        grow_sb3_buffer(self._model.replay_buffer, size)
        self._model.buffer_size = size
        self._model.set_random_seed(seed)


def _silent_logger() -> Logger:
    """An SB3 logger with no outputs: the harness reads its values. Left to itself, every learn()
    call would configure one that creates an empty /tmp/SB3-<time> folder."""
    return Logger(folder=None, output_formats=[])


def sb3_kwargs(arm: ArmSpec, env: gym.Env, total_steps: int) -> dict[str, Any]:
    """The SB3 constructor's keyword arguments for the arm's hyperparameters."""
    kwargs = dict(arm.hyperparameters)
    kwargs["policy_kwargs"] = {"net_arch": list(kwargs.pop("net_arch"))}
    kwargs["buffer_size"] = capped_buffer(kwargs["buffer_size"], total_steps)
    for name in ("ent_coef", "target_entropy"):
        if name in kwargs:
            kwargs[name] = parse_coefficient(kwargs[name])
    if arm.exploration_sigma is not None:
        dims = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(mean=np.zeros(dims), sigma=arm.exploration_sigma * np.ones(dims))
    return kwargs


def _sb3_key(name: str) -> str:
    """The key under which SB3's algorithms record a loss in their logger."""
    return f"train/{name}"


def _reported_losses(logger: Logger, names: tuple[str, ...]) -> dict[str, float]:
    """The latest values SB3 reported of the named losses, by name; those it has not reported are left out."""
    reported = logger.name_to_value
    return {name: float(reported[_sb3_key(name)]) for name in names if _sb3_key(name) in reported}


class _LossSampler(BaseCallback):
    """Reads SB3's latest reported losses every ``LOSS_INTERVAL`` steps."""

    def __init__(self, on_losses: LossSink, names: tuple[str, ...]) -> None:
        super().__init__()
        self._on_losses = on_losses
        self._names = names

    def _on_step(self) -> bool:
        if self.num_timesteps % LOSS_INTERVAL == 0:
            values = _reported_losses(self.model.logger, self._names)
            if values:
                self._on_losses(self.num_timesteps, values)
        return True


class CAPQLTrainer(Trainer):
    """morl-baselines CAPQL with the arm's hyperparameters, trained through its own ``train``."""

    loss_names = ("actor_loss", "critic_loss")

    def __init__(
        self, arm: ArmSpec, env: gym.Env, seed: int, on_losses: LossSink, total_steps: int, ref_point: np.ndarray
    ) -> None:
        from morl_baselines.multi_policy.capql.capql import CAPQL

        kwargs = dict(arm.hyperparameters)
        kwargs["net_arch"] = list(kwargs["net_arch"])
        kwargs["buffer_size"] = capped_buffer(kwargs["buffer_size"], total_steps)
        self._env = env
        self._on_losses = on_losses
        self._ref_point = ref_point
        _seed_capql(env, seed)  # CAPQL seeds none of them: networks, weights, replay sampling, env
        self._agent = CAPQL(env, **kwargs, log=False, seed=seed, device="cpu")

    @property
    def steps(self) -> int:
        return int(self._agent.global_step)

    @property
    def model(self) -> Any:
        return self._agent

    def learn(self, steps: int) -> None:
        with _reports_to(self._report):
            # With log on, CAPQL's update reports its losses, and train() would evaluate (over
            # 100 weights x 5 episodes) when global_step hits eval_freq: never, as the harness
            # evaluates at a bounded cost itself. No info carries "episode", so no episode logging.
            self._agent.log = True
            try:
                self._agent.train(
                    total_timesteps=steps,
                    eval_env=self._env,
                    ref_point=self._ref_point,
                    eval_freq=sys.maxsize,
                    reset_num_timesteps=False,
                )
            except StopRequested:
                # train() counts a step before taking it; the stop came before the env stepped.
                self._agent.global_step -= 1
                raise
            finally:
                self._agent.log = False

    def _report(self, data: Mapping[str, Any]) -> None:
        if "losses/critic_loss" in data:
            losses = {"actor_loss": data["losses/policy_loss"], "critic_loss": data["losses/critic_loss"]}
            self._on_losses(int(data["global_step"]), losses)

    def save(self, directory: Path) -> dict[str, Any]:
        # The networks apart from the replay memory, as SB3's model.zip and replay_buffer.pkl: capql.tar then
        # holds tensors only, which torch loads with weights_only (as `python -m bh_dyn_env.evaluation` does).
        self._agent.save(save_dir=str(directory), filename="capql", save_replay_buffer=False)
        with (directory / "replay_buffer.pkl").open("wb") as file:
            pickle.dump(self._agent.replay_buffer, file, protocol=pickle.HIGHEST_PROTOCOL)
        return {"global_step": self._agent.global_step, "num_episodes": self._agent.num_episodes}

    def load(self, directory: Path, state: Mapping[str, Any], seed: int) -> None:
        size = self._agent.buffer_size  # this run's cap, larger than the checkpoint's if chunks were added
        memory = directory / "replay_buffer.pkl"
        inside = not memory.exists()  # as checkpoints before 9b803c7 keep it, in capql.tar
        self._agent.load(str(directory / "capql.tar"), load_replay_buffer=inside)
        if not inside:
            with memory.open("rb") as file:
                self._agent.replay_buffer = pickle.load(file)
        if len(self._agent.replay_buffer) == 0 and int(state["global_step"]) > 0:  # load() keeps a missing one empty
            raise FileNotFoundError(f"{directory} holds CAPQL's networks but no replay memory ({memory.name})")
        grow_capql_memory(self._agent.replay_buffer, size)
        self._agent.global_step = int(state["global_step"])
        self._agent.num_episodes = int(state["num_episodes"])
        _seed_capql(self._env, seed)


def _seed_capql(env: gym.Env, seed: int) -> None:
    """Seed Python's, NumPy's and torch's generators (morl-baselines' seed_everything) and the env."""
    from morl_baselines.common.evaluation import seed_everything

    seed_everything(seed)
    env.reset(seed=seed)
    env.action_space.seed(seed)


class _LibraryReports:
    """Stands in for the ``wandb`` module inside morl-baselines: keeps config, forwards ``log``."""

    def __init__(self, on_log: Callable[[Mapping[str, Any]], None]) -> None:
        self.config: dict[str, Any] = {}
        self._on_log = on_log

    def log(self, data: Mapping[str, Any], **_: Any) -> None:
        self._on_log(data)


@contextmanager
def _reports_to(on_log: Callable[[Mapping[str, Any]], None]) -> Iterator[None]:
    """Point the ``wandb`` names of morl-baselines' CAPQL and MOAgent modules at ``on_log``.

    CAPQL reports losses only through ``wandb.log`` and its config through ``wandb.config``.
    This run's own W&B run is created with ``reinit="create_new"``, so ``wandb.finish()`` at the
    end of ``train()`` finds no global run to end.
    """
    import morl_baselines.common.morl_algorithm as agent_module
    import morl_baselines.multi_policy.capql.capql as capql_module

    tap = _LibraryReports(on_log)
    saved = capql_module.wandb, agent_module.wandb
    capql_module.wandb = agent_module.wandb = tap
    try:
        yield
    finally:
        capql_module.wandb, agent_module.wandb = saved


def loss_names(arm: ArmSpec) -> tuple[str, ...]:
    """The loss columns of the arm's algorithm."""
    return CAPQLTrainer.loss_names if arm.multi_objective else SB3Trainer.loss_names_for(arm.algo)


def make_trainer(
    arm: ArmSpec, env: gym.Env, seed: int, on_losses: LossSink, total_steps: int, ref_point: np.ndarray
) -> Trainer:
    """The trainer of the arm's algorithm."""
    if arm.algo == "capql":
        return CAPQLTrainer(arm, env, seed, on_losses, total_steps, ref_point)
    return SB3Trainer(arm, env, seed, on_losses, total_steps)
