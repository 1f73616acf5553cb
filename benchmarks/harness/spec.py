"""What a benchmark is made of: arms, seeds, budgets and evaluation settings, as plain data.

Worker processes (local or on Ray) receive an :class:`Experiment` and the name of one arm and
one seed; everything here pickles by reference to this module, so a job carries no code.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

Algo = Literal["sac", "td3", "capql"]


@dataclass(frozen=True)
class WrapperSpec:
    """A Gymnasium wrapper named by entry point (``"module:Class"``) with its keyword arguments."""

    entry_point: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def load(self) -> Callable[..., Any]:
        """The wrapper class; a ValueError names the entry point if it cannot be imported."""
        module, _, name = self.entry_point.partition(":")
        try:
            return getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"wrapper {self.entry_point!r} cannot be imported: {error}") from error


@dataclass(frozen=True)
class ArmSpec:
    """One arm of an experiment: an algorithm as its library ships it, on one environment.

    Attributes:
        name: Short name, used in folder names, CSVs and legends (``sac``, ``capql``, ...).
        label: Legend text.
        algo: ``sac`` or ``td3`` (Stable-Baselines3) or ``capql`` (morl-baselines).
        env_id: The environment it trains on (a multi-objective one for CAPQL).
        hyperparameters: Keyword arguments of the algorithm's config dataclass.
        env_kwargs: Keyword arguments for ``make`` of ``env_id`` and ``vector_env_id``.
        wrappers: Applied to the training and evaluation environments, in order.
        vector_env_id: Multi-objective environment the arm is evaluated on, so that single- and
            multi-objective arms land on the same Pareto axes; ``None``: no such evaluation.
        exploration_sigma: TD3 only: SB3 ``NormalActionNoise`` standard deviation (a fraction of
            the half-range, as SB3 adds it to the normalised action); ``None``: no noise.
    """

    name: str
    label: str
    algo: Algo
    env_id: str
    hyperparameters: Mapping[str, Any]
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    wrappers: tuple[WrapperSpec, ...] = ()
    vector_env_id: str | None = None
    exploration_sigma: float | None = None

    @property
    def multi_objective(self) -> bool:
        """Whether the arm learns from a vector reward (and is conditioned on weights)."""
        return self.algo == "capql"


@dataclass(frozen=True)
class FrontSpec:
    """Evaluation on the vector objectives, resolved from the command line.

    Attributes:
        weights: Weight vectors a multi-objective arm is evaluated with (one point each).
        episodes: Episodes averaged per point (morl-baselines' ``policy_evaluation_mo`` ``rep``).
        max_episode_steps: Evaluation episodes end here, which bounds the evaluation's cost.
        eu_weights: Weights over which the expected utility is averaged (equally spaced).
        ref_point: Hypervolume reference point, one value per objective.
        objective_names: Axis labels, one per objective.
    """

    weights: tuple[tuple[float, ...], ...]
    episodes: int
    max_episode_steps: int
    eu_weights: tuple[tuple[float, ...], ...]
    ref_point: tuple[float, ...]
    objective_names: tuple[str, ...]


@dataclass(frozen=True)
class TrainedPolicy:
    """What a final evaluation receives: a trained model as its library made it, and its origin.

    Attributes:
        arm: The arm that trained it.
        seed: The run's seed.
        steps: Environment steps it was trained for.
        model: An SB3 model (``predict``) or a morl-baselines agent (``eval(obs, w)``).
        weights: For a multi-objective agent, the preference to act with: uniform weights,
            the scalarization that matches the single-objective twin up to scale; else ``None``.
        directory: The run's folder, where an evaluation may leave files of its own.
    """

    arm: ArmSpec
    seed: int
    steps: int
    model: Any
    weights: tuple[float, ...] | None
    directory: Path | None = None


# A final evaluation runs once per arm and seed after training and returns named metrics;
# they are written to the run's final.json and averaged over seeds in metrics.json and the
# summary table. Module-level functions (or instances of module-level classes) pickle to workers.
# One that writes files into the run folder names them in an ``outputs`` attribute: a run that
# trains on past its finish (more chunks on --resume) removes them with final.json.
FinalEvaluation = Callable[[TrainedPolicy], Mapping[str, float]]


def evaluated_after(chunk: int, chunks: int, eval_every: int) -> bool:
    """Whether the front is evaluated after chunk ``chunk`` (from 1) of ``chunks``: every ``eval_every``-th, and
    the last."""
    return chunk % eval_every == 0 or chunk == chunks


@dataclass(frozen=True)
class Experiment:
    """A grid of arms x seeds with a shared budget, and where its outputs go.

    Attributes:
        name: The experiment's name (the script's, unless ``--exp-name`` says otherwise).
        title: One line for plots and the summary.
        preset: The preset the configuration started from.
        directory: The experiment's folder; each run has a folder under ``runs/``.
        stamp: Start time (s since the epoch), part of every run name.
        arms: The arms, in legend order.
        seeds: Every arm runs once per seed.
        chunks: Training chunks per run; each ends with a checkpoint.
        chunk_steps: Environment steps per chunk.
        eval_every: Vector-objective evaluation every this many chunks, and after the last.
        front: Vector-objective evaluation settings; ``None`` if no arm is evaluated so.
        wandb_mode: ``offline``, ``online`` or ``disabled``.
        wandb_project: W&B project.
        wandb_entity: W&B entity (team or user); ``None``: the default one.
        torch_threads: Torch threads per run (one keeps runs reproducible and parallel).
        final_window: Share of each run's steps, at their end, that final figures average over (a run that
            stopped early averages the last share of the steps it took).
        plot_points: Bins along the step axis of the curves.
        config: The full configuration, as given on the command line (for W&B and metrics).
        final_evaluations: Named evaluations of each trained policy (see ``FinalEvaluation``).
    """

    name: str
    title: str
    preset: str
    directory: Path
    stamp: int
    arms: tuple[ArmSpec, ...]
    seeds: tuple[int, ...]
    chunks: int
    chunk_steps: int
    eval_every: int
    front: FrontSpec | None
    wandb_mode: str
    wandb_project: str
    wandb_entity: str | None
    torch_threads: int
    final_window: float
    plot_points: int
    config: Mapping[str, Any]
    final_evaluations: Mapping[str, FinalEvaluation] = field(default_factory=dict)

    @property
    def total_steps(self) -> int:
        """Environment steps per run."""
        return self.chunks * self.chunk_steps

    def arm(self, name: str) -> ArmSpec:
        """The arm called ``name``."""
        for arm in self.arms:
            if arm.name == name:
                return arm
        raise KeyError(f"experiment {self.name} has no arm {name!r}")

    def run_name(self, arm: ArmSpec, seed: int) -> str:
        """CleanRL's run name (env, experiment, seed, time), the experiment carrying the arm."""
        return f"{arm.env_id}__{self.name}-{arm.name}__{seed}__{self.stamp}"

    def run_dir(self, arm: ArmSpec, seed: int) -> Path:
        """The folder of one run."""
        return self.directory / "runs" / self.run_name(arm, seed)

    def evaluates_front(self, arm: ArmSpec) -> bool:
        """Whether ``arm`` gets the periodic vector-objective evaluation."""
        return self.front is not None and arm.vector_env_id is not None
