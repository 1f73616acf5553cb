"""Command-line configuration shared by the experiment scripts, in CleanRL's style.

Every script defines a ``@dataclass`` of arguments (a docstring per field, which tyro turns
into ``--help``) that extends :class:`ExperimentArgs`, and a dict of presets, instances of that
dataclass. ``--preset`` picks the instance that supplies the defaults; every other option
overrides one field of it. ``--resume DIR`` takes the defaults from ``DIR/config.json`` instead,
and refuses options that would change what the saved runs mean.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import socket
import sys
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import gymnasium as gym
import tyro

Preset = Literal["smoke", "short", "paper"]
# Random steps before the first update in the short presets: of their 30,000 steps the paper's
# 10,000 would leave 20,000 to learn from; the paper preset keeps 10,000.
SHORT_LEARNING_STARTS = 2_000
Args = TypeVar("Args", bound="ExperimentArgs")
# Runs reseed NumPy with seed + steps on resume, and evaluations with seed + an offset: half of
# NumPy's 2**32 seeds leaves room for both.
MAX_SEED = 2**31 - 1
# Most equally spaced weight vectors of an evaluation: generated once, in about 10 s for 500 on three objectives.
MAX_SPACED_WEIGHTS = 500

# Where runs report to W&B: a resumed run's W&B run gets its kept history again (RunLogger), so a resume may
# change them, and later resumes keep what it gave (save_resumed), as they keep the chunks it extended to.
KEPT_ON_RESUME = ("wandb_mode", "wandb_project_name", "wandb_entity")
# Options that change how a run executes or is reported, not what it computes: --resume may change them.
EXECUTION_FIELDS = frozenset(
    {"resume", "output_dir", "workers", "backend", "ray_address", "progress", "final_window", "plot_points",
     *KEPT_ON_RESUME}
)  # fmt: skip


@dataclass
class Budget:
    """Training budget: every run takes chunks x chunk_steps environment steps."""

    chunks: int = 40
    """Training chunks, one learn() or train() call each; each ends with a checkpoint."""
    chunk_steps: int = 50_000
    """Environment steps per chunk. The step counter runs on across chunks."""
    eval_every: int = 1
    """Evaluate on the vector objectives every this many chunks (and after the last one)."""

    def check(self) -> None:
        _positive_int("budget.chunks", self.chunks)
        _positive_int("budget.chunk_steps", self.chunk_steps)
        _positive_int("budget.eval_every", self.eval_every)


@dataclass
class SACConfig:
    """Stable-Baselines3 SAC: SB3's defaults, with the paper's code's learning_starts."""

    learning_rate: float = 3e-4
    """Adam learning rate (actor, critics, entropy coefficient)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity; capped at the run's total steps, where it never fills anyway."""
    learning_starts: int = 10_000
    """Uniform random steps before the first update (the paper's code: 10000; SB3's default: 100)."""
    batch_size: int = 256
    """Minibatch size."""
    tau: float = 0.005
    """Polyak coefficient of the target critics."""
    gamma: float = 0.99
    """Discount factor."""
    train_freq: int = 1
    """Environment steps between updates."""
    gradient_steps: int = 1
    """Gradient steps per update."""
    ent_coef: str = "auto"
    """Entropy coefficient: a number, 'auto' (learned) or 'auto_<initial value>'."""
    target_update_interval: int = 1
    """Gradient steps between target updates."""
    target_entropy: str = "auto"
    """Target entropy of the learned coefficient: 'auto' (-action dims) or a number."""
    net_arch: tuple[int, ...] = (256, 256)
    """Hidden layer sizes of actor and critics."""

    def check(self) -> None:
        _off_policy_checks("sac", self)
        _coefficient("sac.ent_coef", self.ent_coef, auto_prefix=True)
        _coefficient("sac.target_entropy", self.target_entropy, auto_prefix=False)
        _positive_int("sac.target_update_interval", self.target_update_interval)


@dataclass
class TD3Config:
    """Stable-Baselines3 TD3 with rl-zoo3's tuned MuJoCo learning rate, batch, network and learning_starts."""

    learning_rate: float = 1e-3
    """Adam learning rate of actor and critics (the paper preset, as rl-zoo3's MuJoCo TD3: 1e-3)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity; capped at the run's total steps, where it never fills anyway."""
    learning_starts: int = 10_000
    """Uniform random steps before the first update (the paper preset: 10000)."""
    batch_size: int = 256
    """Minibatch size (the paper preset: 256)."""
    tau: float = 0.005
    """Polyak coefficient of the targets."""
    gamma: float = 0.99
    """Discount factor."""
    train_freq: int = 1
    """Environment steps between updates."""
    gradient_steps: int = 1
    """Gradient steps per update."""
    policy_delay: int = 2
    """Critic updates per actor update."""
    target_policy_noise: float = 0.2
    """Standard deviation of the target policy smoothing noise."""
    target_noise_clip: float = 0.5
    """Clip of the target policy smoothing noise."""
    net_arch: tuple[int, ...] = (400, 300)
    """Hidden layer sizes of actor and critics (the paper preset: [400, 300])."""

    def check(self) -> None:
        _off_policy_checks("td3", self)
        _positive_int("td3.policy_delay", self.policy_delay)
        _non_negative("td3.target_policy_noise", self.target_policy_noise)
        _non_negative("td3.target_noise_clip", self.target_noise_clip)


@dataclass
class CAPQLConfig:
    """morl-baselines CAPQL with the paper preset's gamma, learning_starts, batch size and alpha."""

    learning_rate: float = 3e-4
    """Adam learning rate of policy and Q-networks."""
    gamma: float = 0.99
    """Discount factor (the paper preset: 0.99)."""
    tau: float = 0.005
    """Polyak coefficient of the target Q-networks."""
    buffer_size: int = 1_000_000
    """Replay memory capacity; capped at the run's total steps, where it never fills anyway."""
    net_arch: tuple[int, ...] = (256, 256)
    """Hidden layer sizes of policy and Q-networks."""
    batch_size: int = 256
    """Minibatch size (the paper preset: 256)."""
    num_q_nets: int = 2
    """Q-networks (the minimum of them is the target)."""
    alpha: float = 0.005
    """Entropy regularisation coefficient (the paper preset: 0.005)."""
    learning_starts: int = 1000
    """Uniform random steps before the first update (the paper preset: 1000); at least batch_size."""
    gradient_updates: int = 1
    """Gradient updates per environment step."""

    def check(self) -> None:
        _positive("capql.learning_rate", self.learning_rate)
        _unit_interval("capql.gamma", self.gamma)
        _unit_interval("capql.tau", self.tau)
        _positive_int("capql.buffer_size", self.buffer_size)
        _net_arch("capql.net_arch", self.net_arch)
        _positive_int("capql.batch_size", self.batch_size)
        _positive_int("capql.num_q_nets", self.num_q_nets)
        _non_negative("capql.alpha", self.alpha)
        _positive_int("capql.gradient_updates", self.gradient_updates)
        for name in ("learning_starts", "buffer_size"):  # CAPQL samples a batch without replacement
            if getattr(self, name) < self.batch_size:
                raise ValueError(
                    f"capql.{name} ({getattr(self, name)}) must be at least capql.batch_size ({self.batch_size}): "
                    "morl-baselines CAPQL samples a full batch of distinct transitions at every update"
                )


@dataclass
class FrontConfig:
    """Evaluation on the vector objectives, through morl-baselines' evaluation utilities."""

    n_weights: int = 15
    """Equally spaced weight vectors (morl-baselines' equally_spaced_weights) CAPQL is evaluated with."""
    weights: tuple[str, ...] = ()
    """Explicit weight vectors instead, each comma-separated ('0.5,0.25,0.25'), non-negative, summing to 1."""
    episodes: int = 2
    """Episodes averaged per point."""
    max_episode_steps: int = 1000
    """Evaluation episodes end here (bounds the cost: at most n_weights x episodes x this many steps)."""
    eu_weights: int = 50
    """Equally spaced weights the expected utility averages over."""
    ref_point: tuple[float, ...] | None = None
    """Hypervolume reference point; default: per-step floors of the environment's objectives x max_episode_steps."""
    max_cost: float = 1.0
    """Refuse settings whose evaluation steps exceed this many per training step between evaluations.
    An evaluation step (no gradients) costs about a twentieth of a training step here, so 1.0 keeps
    evaluation near 5% of the run's time."""

    def check(self) -> None:
        _positive_int("front.n_weights", self.n_weights)
        _positive_int("front.episodes", self.episodes)
        _positive_int("front.max_episode_steps", self.max_episode_steps)
        _positive_int("front.eu_weights", self.eu_weights)
        for name in ("n_weights", "eu_weights"):
            if getattr(self, name) > MAX_SPACED_WEIGHTS:
                raise ValueError(
                    f"front.{name} ({getattr(self, name)}) must be at most {MAX_SPACED_WEIGHTS}: morl-baselines' "
                    "equally spaced weights (pymoo's Riesz energy) take about 30 s for 1,000 on three objectives, "
                    "and fail for 20,000"
                )
        _positive("front.max_cost", self.max_cost)
        if self.ref_point is not None and not all(math.isfinite(v) for v in self.ref_point):
            raise ValueError(f"front.ref_point must be finite numbers, got {self.ref_point}")

    def parsed_weights(self, reward_dim: int) -> tuple[tuple[float, ...], ...]:
        """The explicit weights as vectors of ``reward_dim`` numbers; a ValueError names a bad one."""
        vectors = []
        for text in self.weights:
            try:
                vector = tuple(float(v) for v in text.split(","))
            except ValueError:
                raise ValueError(f"front.weights: {text!r} is not comma-separated numbers") from None
            if len(vector) != reward_dim:
                raise ValueError(f"front.weights: {text!r} has {len(vector)} values, the objectives are {reward_dim}")
            if min(vector) < 0 or not math.isclose(sum(vector), 1.0, abs_tol=1e-6):
                raise ValueError(f"front.weights: {text!r} must be non-negative and sum to 1")
            if vector in vectors:  # evaluated twice, it would count as two points of the front
                raise ValueError(f"front.weights: {text!r} is given twice")
            vectors.append(vector)
        return tuple(vectors)


@dataclass
class RobustnessConfig:
    """Robustness and cost of transport of the final policies (bh_dyn_env.evaluation), per arm and seed."""

    enabled: bool = True
    """Evaluate the final policies under perturbations after training."""
    conditions: tuple[str, ...] = ()
    """Conditions of bh_dyn_env.evaluation.default_conditions to run; empty: all of them."""
    episodes: int = 5
    """Episodes per condition (reset seeds 0..episodes-1, the same for every policy)."""
    max_steps: int = 1000
    """Evaluation episodes end here; reaching it counts as survival."""

    def check(self, env_id: str, env_kwargs: Mapping[str, Any]) -> None:
        """Refuse, before training, what the evaluation of the final policies would fail on."""
        from bh_dyn_env.evaluation import check_setup, default_conditions, require_measurable

        _positive_int("robustness.episodes", self.episodes)
        _positive_int("robustness.max_steps", self.max_steps)
        unknown = set(self.conditions) - {c.name for c in default_conditions(env_id)}
        if unknown:
            raise ValueError(f"robustness.conditions: {', '.join(sorted(unknown))} not available for {env_id}")
        if not self.enabled:
            return
        from harness.robustness import chosen_conditions, evaluated_env_kwargs

        kwargs = evaluated_env_kwargs(env_kwargs)
        try:
            check_setup(chosen_conditions(self.conditions, env_id), kwargs)
            env = gym.make(env_id, disable_env_checker=True, **kwargs)
            require_measurable(env, env_id)
        except (ValueError, TypeError, gym.error.Error) as error:  # TypeError: a keyword the env does not take
            raise ValueError(f"robustness: {error}; pass --robustness.no-enabled to train without it") from None
        env.close()

    def evaluations(self) -> dict[str, Any]:
        """The final evaluations these options ask for (none when disabled)."""
        from harness.robustness import RobustnessEvaluation

        if not self.enabled:
            return {}
        return {"robustness": RobustnessEvaluation(self.conditions, self.episodes, self.max_steps)}


@dataclass
class ExperimentArgs:
    """Options every experiment script has."""

    preset: Preset = "paper"
    """Defaults to start from: smoke (the test suite's, under 2 minutes), short (about 30 minutes
    on 2 CPU cores), paper (the paper's setup as far as it is known, 40 x 50k steps; see
    benchmarks/README.md for where each value comes from)."""
    exp_name: str = "experiment"
    """Name of the experiment, in folder and run names."""
    env_id: str = "bh-dyn-v0"
    """Single-objective environment (the SB3 arms train on it); the experiment's folder is named after it."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds; every arm runs once per seed."""
    arms: tuple[str, ...] = ()
    """Arms to run, in legend order; each script names its arms."""
    output_dir: Path = Path("runs")
    """Folder that receives the experiment's folder."""
    resume: Path | None = None
    """An experiment folder to continue from its checkpoints (its saved configuration is the default)."""
    workers: int = 0
    """Runs in parallel (local worker processes or Ray tasks); 0: one per CPU core."""
    backend: Literal["local", "ray"] = "local"
    """Where runs execute: local worker processes, or Ray tasks (pip install 'bh-dyn-env[ray]')."""
    ray_address: str | None = None
    """Ray cluster to join (ray.init's address); None starts a local one. The output folder must be
    storage every node shares."""
    torch_threads: int = 1
    """Torch threads per run; 1 keeps runs reproducible and lets workers share the cores."""
    wandb_mode: Literal["offline", "online", "disabled"] = "offline"
    """W&B mode: offline needs no account (upload later with wandb sync), online logs live."""
    wandb_project_name: str = "bh-dyn-env"
    """W&B project."""
    wandb_entity: str | None = None
    """W&B entity (team or user); None: your default one."""
    progress: bool = True
    """Progress bars (shown on a terminal only)."""
    final_window: float = 0.1
    """Share of each run's steps, at their end, whose episodes make the final figures of the summary."""
    plot_points: int = 50
    """Bins along the step axis of the curves."""
    env_kwargs: str = "{}"
    """JSON object of keyword arguments for every environment of the experiment, e.g. '{"efficiency_form": "paper"}'."""
    budget: Budget = field(default_factory=Budget)

    def check(self) -> None:
        """Raise a ValueError naming the first bad option."""
        if not self.seeds:
            raise ValueError("seeds must name at least one seed")
        if len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
            raise ValueError(f"seeds must be distinct non-negative integers, got {self.seeds}")
        if max(self.seeds) > MAX_SEED:
            raise ValueError(f"seeds must be at most {MAX_SEED:,}: NumPy's seeds end at 2**32, and runs add steps")
        if self.resume is None:
            _check_output_dir(self.output_dir)
        if self.resume is None and self.ray_address is not None and self.backend != "ray":
            # (a resume may leave the Ray cluster it was saved with for local workers)
            raise ValueError(f"ray_address is for --backend ray, but the backend is {self.backend!r}")
        if self.backend == "ray" and self.ray_address is not None:
            _check_ray_address(self.ray_address)
        if not self.arms or len(set(self.arms)) != len(self.arms):
            raise ValueError(f"arms must name distinct arms, got {self.arms}")
        if not self.exp_name or any(c in self.exp_name for c in "/\\ "):
            raise ValueError(f"exp_name must be a non-empty name without spaces or slashes, got {self.exp_name!r}")
        if self.workers < 0:
            raise ValueError(f"workers must be 0 (one per core) or positive, got {self.workers}")
        _positive_int("torch_threads", self.torch_threads)
        if not 0 < self.final_window <= 1:
            raise ValueError(f"final_window must lie in (0, 1], got {self.final_window}")
        if self.plot_points < 2:
            raise ValueError(f"plot_points must be at least 2, got {self.plot_points}")
        self.parsed_env_kwargs()
        self.budget.check()
        if self.wandb_mode != "disabled":  # a name W&B never sees is no error
            _check_wandb_project(self.wandb_project_name)
        if self.wandb_mode == "online" and not _wandb_credentials():
            raise ValueError(
                "wandb_mode online needs W&B credentials (wandb login, or WANDB_API_KEY); "
                "--wandb-mode offline needs none, and wandb sync uploads later"
            )

    def parsed_env_kwargs(self) -> dict[str, Any]:
        """``env_kwargs`` as a dict; a ValueError if it is not a JSON object."""
        try:
            kwargs = json.loads(self.env_kwargs)
        except json.JSONDecodeError as error:
            raise ValueError(f"env_kwargs is not valid JSON: {error}") from None
        if not isinstance(kwargs, dict):
            raise ValueError(f"env_kwargs must be a JSON object, got {self.env_kwargs!r}")
        return kwargs


def parse(
    args_type: type[Args], presets: Mapping[str, Args], argv: Sequence[str] | None = None, script: str | None = None
) -> Args:
    """The script's arguments: a preset (or a saved configuration) overridden by the command line.

    ``script``: the running script's file name; a folder ``--resume`` names must be one of its
    experiments.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    early = argparse.ArgumentParser(add_help=False)
    early.add_argument("--preset", choices=list(presets), default="paper")
    early.add_argument("--resume", type=Path, default=None)
    known, _ = early.parse_known_args(argv)
    default = load_saved(args_type, known.resume, script) if known.resume is not None else presets[known.preset]
    args = tyro.cli(args_type, default=copy.deepcopy(default), args=argv, description=args_type.__doc__)
    if known.resume is not None:
        check_resumable(default, args)
    return args


def saved_config_path(directory: Path) -> Path:
    return Path(directory) / "config.json"


def read_saved(directory: Path) -> dict[str, Any]:
    """An experiment folder's ``config.json``, or a ValueError naming the file and what is wrong with it."""
    path = saved_config_path(directory)
    if not path.is_file():
        raise ValueError(f"--resume {directory}: no experiment there ({path.name} is missing)")
    try:
        saved = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"--resume {directory}: {path} is not valid JSON ({error})") from None
    missing = [key for key in ("script", "stamp", "args") if not isinstance(saved, dict) or key not in saved]
    if missing:
        raise ValueError(f"--resume {directory}: {path} is not an experiment's configuration (no {', '.join(missing)})")
    return saved


def load_saved(args_type: type[Args], directory: Path, script: str | None = None) -> Args:
    """The configuration an experiment folder was started with (by ``script``, when given)."""
    saved = read_saved(directory)
    if script is not None and saved["script"] != script:
        raise ValueError(f"--resume {directory}: an experiment of {saved['script']}, not of {script}")
    return from_dict(args_type, saved["args"])


def _wandb_credentials() -> bool:
    """Whether W&B has an API key (from ``wandb login`` or the environment), asked without a prompt or network."""
    import wandb

    try:
        return bool(wandb.login(prompt=False, verify=False))
    except wandb.errors.Error as error:  # e.g. a WANDB_API_KEY of the wrong form
        raise ValueError(f"wandb_mode online: W&B refuses the credentials it finds: {error}") from None


def _check_wandb_project(name: str) -> None:
    """Refuse a project name W&B refuses (by its own rule), which failed every run at its start."""
    import wandb

    if not name:
        raise ValueError("wandb_project_name must not be empty")
    try:
        wandb.Settings(project=name)
    except wandb.errors.UsageError as error:
        raise ValueError(f"wandb_project_name: {error}") from None


def _check_ray_address(address: str) -> None:
    """Refuse a Ray address where nothing answers: Ray itself would retry without end."""
    if address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"ray_address must be host:port, ray://host:port or auto, got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as error:
        raise ValueError(f"ray_address {address!r}: no Ray cluster answers there ({error})") from None


def _check_output_dir(path: Path) -> None:
    """Refuse an output folder that is, or lies under, a file: the experiment's folder could not be made."""
    existing = next(p for p in (path, *path.absolute().parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"output_dir {str(path)!r} cannot be a folder: {str(existing)!r} is a file")


def save_resumed(directory: Path, args: ExperimentArgs) -> None:
    """Record in the folder's configuration the chunk count a resume extended it to and the W&B options it
    gave, so that a later plain ``--resume`` reports the extended runs, to the same W&B runs."""
    saved = read_saved(directory)
    saved["args"]["budget"]["chunks"] = args.budget.chunks
    saved["args"].update({name: getattr(args, name) for name in KEPT_ON_RESUME})
    saved_config_path(directory).write_text(json.dumps(saved, indent=2))


def to_dict(args: ExperimentArgs) -> dict[str, Any]:
    """The arguments as JSON-ready data."""
    return json.loads(json.dumps(asdict(args), default=str))


def from_dict(cls: type, data: Mapping[str, Any]) -> Any:
    """Rebuild a (nested) arguments dataclass from :func:`to_dict`'s output."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        hint, value = hints[f.name], data[f.name]
        if dataclasses.is_dataclass(hint):
            value = from_dict(hint, value)
        elif isinstance(value, list):
            value = tuple(value)
        elif value is not None and Path in _type_options(hint):
            value = Path(value)
        values[f.name] = value
    return cls(**values)


def _type_options(hint: Any) -> tuple[Any, ...]:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return typing.get_args(hint)
    return (hint,)


def check_resumable(saved: ExperimentArgs, given: ExperimentArgs) -> None:
    """Refuse options that differ from the saved configuration, except execution options and more chunks."""
    before, after = _flatten(to_dict(saved)), _flatten(to_dict(given))
    changed = [
        key
        for key in sorted(set(before) | set(after))
        if key.split(".")[0] not in EXECUTION_FIELDS and key != "budget.chunks" and before.get(key) != after.get(key)
    ]
    if changed:
        details = ", ".join(f"{key} (saved {before.get(key)!r}, given {after.get(key)!r})" for key in changed)
        raise ValueError(f"--resume continues the saved configuration; these options differ from it: {details}")
    if given.budget.chunks < saved.budget.chunks:
        raise ValueError(f"--resume may add chunks, not remove them (saved {saved.budget.chunks})")


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    flat = {}
    for key, value in data.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def check_makes(env_ids: Iterable[str], env_kwargs: Mapping[str, Any]) -> None:
    """Refuse an id or env_kwargs that ``gym.make`` refuses, named as such, before the checks that build on
    the env (the robustness evaluation's took the env's errors for its own)."""
    import mo_gymnasium  # noqa: F401  (registers MO-Gymnasium's ids, as bh_dyn_env does the package's)

    import bh_dyn_env  # noqa: F401

    for env_id in env_ids:
        try:
            gym.make(env_id, disable_env_checker=True, **env_kwargs).close()
        except (ValueError, TypeError, gym.error.Error) as error:  # TypeError: a keyword the env does not take
            raise ValueError(f"cannot make {env_id!r} with env_kwargs {dict(env_kwargs)}: {error}") from None


def _off_policy_checks(prefix: str, config: SACConfig | TD3Config) -> None:
    _positive(f"{prefix}.learning_rate", config.learning_rate)
    _positive_int(f"{prefix}.buffer_size", config.buffer_size)
    _non_negative(f"{prefix}.learning_starts", config.learning_starts)
    _positive_int(f"{prefix}.batch_size", config.batch_size)
    _unit_interval(f"{prefix}.tau", config.tau)
    _unit_interval(f"{prefix}.gamma", config.gamma)
    _positive_int(f"{prefix}.train_freq", config.train_freq)
    _positive_int(f"{prefix}.gradient_steps", config.gradient_steps)
    _net_arch(f"{prefix}.net_arch", config.net_arch)


def parse_coefficient(text: str) -> float | str:
    """A number, or an SB3 'auto'/'auto_<x>' string, as SB3 takes it."""
    try:
        return float(text)
    except ValueError:
        return text


def _coefficient(name: str, text: str, auto_prefix: bool) -> None:
    """An entropy coefficient (``auto_prefix``: non-negative, or 'auto_<positive initial value>') or target."""
    value = parse_coefficient(text)
    if isinstance(value, float):
        if math.isfinite(value) and not (auto_prefix and value < 0):
            return
    elif value == "auto":
        return
    elif auto_prefix and value.startswith("auto_"):
        try:
            initial = float(value[5:])
        except ValueError:
            initial = math.nan
        if math.isfinite(initial) and initial > 0:  # SB3 takes the log of it
            return
    allowed = "a non-negative number, 'auto' or 'auto_<positive number>'" if auto_prefix else "a number or 'auto'"
    raise ValueError(f"{name} must be {allowed}, got {text!r}")


def _positive_int(name: str, value: int) -> None:
    if not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a non-negative number, got {value!r}")


def _unit_interval(name: str, value: float) -> None:
    if not 0 < value <= 1:
        raise ValueError(f"{name} must lie in (0, 1], got {value!r}")


def _net_arch(name: str, sizes: tuple[int, ...]) -> None:
    if not sizes or min(sizes) < 1:
        raise ValueError(f"{name} must be one or more positive layer sizes, got {sizes!r}")
