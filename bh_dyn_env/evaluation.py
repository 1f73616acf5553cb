"""Robustness evaluation: a policy walking under pushes, friction, mass, noise and rough ground.

The paper rewards robustness (tracking the LIPM reference) but never measures it. This module
measures it: it runs a policy for several seeds under each perturbation condition and reports
survival rate, distance, mean forward speed, cost of transport (mechanical energy over weight
times distance) and reference tracking error, as JSON, a plot and a table::

    python -m bh_dyn_env.evaluation --policy zero --seeds 5 --out runs/robustness
    python -m bh_dyn_env.evaluation --policy path/to/sac_model.zip --algo sac --out runs/robustness
    python -m bh_dyn_env.evaluation --policy capql.tar --algo capql --weights 0.4 0.3 0.3 --env mo-bh-dyn-v0

or from Python::

    from bh_dyn_env.evaluation import evaluate
    report = evaluate(model)            # an SB3 model, a callable obs -> action, ...
    report = evaluate(agent, weights=w)  # a morl-baselines agent with a weight vector
    print(report.table())
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import pickle
import re
import statistics
import tempfile
import warnings
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import find_highest_version, get_env_id, parse_env_id

from bh_dyn_env._checks import is_integer, mujoco_base, refuse_masked
from bh_dyn_env.perturbations import FrictionScale, MassScale, ObservationNoise, Push, RoughTerrain
from bh_dyn_env.wrappers import ActionNoise, wrapper_chain

__all__ = [
    "BASELINES",
    "Condition",
    "ConditionResult",
    "Baseline",
    "EpisodeResult",
    "OWN_ENV_KWARGS",
    "RobustnessReport",
    "as_policy",
    "check_policy",
    "check_setup",
    "default_conditions",
    "evaluate",
    "hold_policy",
    "random_policy",
    "require_measurable",
    "zero_policy",
]

Policy = Callable[[np.ndarray], np.ndarray]
# Below this forward distance (m) the cost of transport is not defined.
MIN_DISTANCE = 0.05
# Environment keywords evaluate() sets itself: max_steps is the episode limit, and a fall ends an episode.
OWN_ENV_KWARGS = ("max_episode_steps", "terminate_when_unhealthy")


@dataclass(frozen=True)
class Condition:
    """A perturbation condition: a wrapper applied to the environment, and env keywords.

    Attributes:
        name: Short name used in reports.
        description: What the condition does, in words.
        wrap: Wraps a freshly made environment; ``None`` leaves it nominal.
        env_kwargs: Keyword arguments for ``gym.make`` (e.g. another scene).
    """

    name: str
    description: str
    wrap: Callable[[gym.Env], gym.Env] | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)


# Environments built on the BH scene, for which the package ships the height-field scene.
ROUGH_SCENE_ENVS = ("bh-dyn-v0", "mo-bh-dyn-v0")
ROUGH_FLAT_RADIUS = 0.3


def default_conditions(env_id: str = "bh-dyn-v0") -> tuple[Condition, ...]:
    """The standard set: nominal and one or two strengths of each perturbation.

    Uneven ground needs a height-field scene; the package ships one for the BH biped only, so
    other environments get every condition but that one.
    """
    conditions = (
        Condition("nominal", "no perturbation"),
        Condition("push_0.3", "0.3 m/s kick every 2 s", lambda env: Push(env, speed=0.3, interval=2.0)),
        Condition("push_0.6", "0.6 m/s kick every 2 s", lambda env: Push(env, speed=0.6, interval=2.0)),
        Condition("friction_0.5", "floor friction x 0.5", lambda env: FrictionScale(env, scale=0.5)),
        Condition("mass_1.2", "link masses x 1.2", lambda env: MassScale(env, scale=1.2)),
        Condition(
            "actuator_noise_0.1",
            "actuator noise, 10% of the torque half-range",
            lambda env: ActionNoise(env, sigma=0.1),
        ),
        Condition("obs_noise_0.05", "observation noise, std 0.05", lambda env: ObservationNoise(env, sigma=0.05)),
    )
    if _registered_id(env_id) not in ROUGH_SCENE_ENVS:
        return conditions
    # Level ground under the standing robot only (its soles reach 0.29 m from the origin), so that a policy
    # meets the bumps within its first steps; RoughTerrain's default keeps 0.8 m level.
    rough = Condition(
        "rough_0.03",
        f"bumps up to 3 cm, beyond {ROUGH_FLAT_RADIUS} m of level ground",
        lambda env: RoughTerrain(env, height=0.03, flat_radius=ROUGH_FLAT_RADIUS),
        {"xml_file": "scene_rough.xml"},
    )
    return (*conditions, rough)


def _registered_id(env_id: str) -> str:
    """The id ``gym.make`` makes for ``env_id``: "bh_dyn_env:bh-dyn-v0" (whose module it imports) and the
    unversioned "bh-dyn" make "bh-dyn-v0". A malformed id is returned as given, for make's error to name."""
    env_id = _checked_env_id(env_id).split(":")[-1]
    try:
        namespace, name, version = parse_env_id(env_id)
    except gym.error.Error:
        return env_id
    return get_env_id(namespace, name, find_highest_version(namespace, name) if version is None else version)


def as_policy(policy: Any, weights: Sequence[float] | None = None) -> Policy:
    """A callable obs -> action from an SB3 model, a morl-baselines agent and weights, or a callable.

    Args:
        policy: An object with SB3's ``predict`` (used deterministically), an object with
            morl-baselines' ``eval(obs, w)`` (needs ``weights``), or a callable.
        weights: Preference weights for a multi-objective agent: one finite non-negative number
            per objective (``policy.reward_dim`` where it has one), not all zero.
    """
    if weights is not None:
        if not hasattr(policy, "eval"):
            raise ValueError("weights were given, but the policy has no morl-baselines eval(obs, w) method")
        w = _checked_weights(weights, getattr(policy, "reward_dim", None))
        return lambda obs: policy.eval(obs, w)
    if hasattr(policy, "predict"):
        return lambda obs: policy.predict(obs, deterministic=True)[0]
    baseline = next((name for name, b in BASELINES.items() if policy is b.make), None)
    if baseline is not None:  # it would be called with observations for an env
        raise ValueError(f"{policy.__name__} builds a policy for an env: pass BASELINES[{baseline!r}] to evaluate")
    if callable(policy):
        return policy
    raise ValueError(f"policy must be an SB3 model, a morl-baselines agent with weights, or a callable, got {policy!r}")


def zero_policy(env: gym.Env) -> Policy:
    """All-zero torques."""
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    return lambda obs: action


def random_policy(env: gym.Env, seed: int = 0) -> Policy:
    """Uniform random actions from the env's action space, seeded with ``seed`` (for use outside
    :func:`evaluate`, which reseeds the space with each episode's reset seed, so that an episode's actions
    depend on its seed alone)."""
    env.action_space.seed(seed)
    return lambda obs: env.action_space.sample()


def hold_policy(env: gym.Env, kp: float = 500.0, kd: float = 5.0) -> Policy:
    """A joint-space PD controller holding the home posture: a standing baseline.

    Reads joint angles and rates from the simulation rather than the observation, so it works
    with any observation layout.
    """
    base = mujoco_base(env, "hold_policy")
    model, data = base.model, base.data
    joints = model.actuator_trnid[:, 0]
    qpos, dofs = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
    target = base.init_qpos[qpos]
    gear = model.actuator_gear[:, 0]
    low, high = env.action_space.low, env.action_space.high

    def act(obs: np.ndarray) -> np.ndarray:
        torque = kp * (target - data.qpos[qpos]) - kd * data.qvel[dofs]
        return np.clip(torque / gear, low, high).astype(env.action_space.dtype)

    return act


@dataclass(frozen=True)
class Baseline:
    """A policy built anew for each condition's environment, from its spaces or simulation.

    Attributes:
        name: Name in reports.
        make: Builds the policy for an environment.
    """

    name: str
    make: Callable[[gym.Env], Policy]


# The reference policies the CLI's --policy names: zero torques, uniform random actions, a PD hold of home.
BASELINES = {
    "zero": Baseline("zero torque", zero_policy),
    "random": Baseline("uniform random", random_policy),
    "hold": Baseline("PD hold of home", hold_policy),
}


@dataclass(frozen=True)
class EpisodeResult:
    """Measured quantities of one episode.

    Attributes:
        seed: Reset seed.
        survived: The episode reached ``max_steps`` without terminating.
        steps: Steps taken.
        distance: CoM displacement along the walking direction (m).
        speed: Mean forward speed, distance over duration (m/s).
        energy: Mechanical energy spent by the actuators, sum of ``|torque x joint speed| dt`` (J), the power
            sampled at the end of each control step (the step's ``info["mechanical_energy"]``).
        cost_of_transport: ``energy / (m g distance)``; ``None`` below 5 cm of progress.
        com_error: Mean distance of the CoM from the reference (m).
        feet_error: Mean distance of a foot frame from its reference (m, RMS over the two feet).
        joint_error: Mean RMS joint-angle error from the reference (rad).
    """

    seed: int
    survived: bool
    steps: int
    distance: float
    speed: float
    energy: float
    cost_of_transport: float | None
    com_error: float
    feet_error: float
    joint_error: float


@dataclass(frozen=True)
class ConditionResult:
    """All episodes of one condition, and their aggregate."""

    name: str
    description: str
    episodes: tuple[EpisodeResult, ...]

    def summary(self) -> dict[str, float | None]:
        """Survival rate, and mean and standard deviation of each measured quantity.

        The cost of transport averages only the episodes that made 5 cm of progress;
        ``cost_of_transport_episodes`` says how many of the ``episodes`` those were.
        """
        out: dict[str, float | None] = {
            "survival_rate": statistics.fmean(e.survived for e in self.episodes),
            "episodes": len(self.episodes),
            "cost_of_transport_episodes": sum(e.cost_of_transport is not None for e in self.episodes),
        }
        for key in ("distance", "speed", "energy", "cost_of_transport", "com_error", "feet_error", "joint_error"):
            values = [getattr(e, key) for e in self.episodes if getattr(e, key) is not None]
            out[key] = statistics.fmean(values) if values else None
            out[f"{key}_std"] = statistics.pstdev(values) if values else None
        return out


@dataclass(frozen=True)
class RobustnessReport:
    """The result of :func:`evaluate`: one :class:`ConditionResult` per condition, and what set them up.

    Attributes:
        env_id: The environment every condition ran on.
        policy: The policy's name: ``policy_name``, else a baseline's name or the policy's class name.
        max_steps: Episodes ended at this many steps, which count as survival.
        seeds: The reset seeds, one episode each per condition.
        conditions: One result per condition, in the order given.
        weights: The preference weights given for a multi-objective agent, else ``None``.
        env_kwargs: The keywords every environment was made with.
    """

    env_id: str
    policy: str
    max_steps: int
    seeds: tuple[int, ...]
    conditions: tuple[ConditionResult, ...]
    weights: tuple[float, ...] | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "env_id": self.env_id,
            "policy": self.policy,
            "max_steps": self.max_steps,
            "seeds": list(self.seeds),
            "weights": None if self.weights is None else list(self.weights),
            "env_kwargs": dict(self.env_kwargs),
            "conditions": {
                c.name: {
                    "description": c.description,
                    "summary": c.summary(),
                    "episodes": [asdict(e) for e in c.episodes],
                }
                for c in self.conditions
            },
        }

    def save_json(self, path: str | Path) -> Path:
        path = Path(path)
        # An env keyword JSON cannot hold (a GaitParameters) is written as its repr.
        path.write_text(json.dumps(self.to_dict(), indent=2, default=repr))
        return path

    def table(self) -> str:
        """A plain-text table, one row per condition."""
        header = f"{'condition':20s} {'survival':>8s} {'distance m':>11s} {'speed m/s':>10s} {'CoT (episodes)':>15s} "
        header += f"{'CoM err m':>10s} {'joint err rad':>13s}"
        rows = [header, "-" * len(header)]
        for condition in self.conditions:
            s = condition.summary()
            cot = "n/a" if s["cost_of_transport"] is None else f"{s['cost_of_transport']:.2f}"
            cot += f" ({s['cost_of_transport_episodes']}/{s['episodes']})"  # those with 5 cm of progress
            rows.append(
                f"{condition.name:20s} {s['survival_rate']:8.0%} {s['distance']:11.2f} {s['speed']:10.3f} {cot:>15s} "
                f"{s['com_error']:10.3f} {s['joint_error']:13.3f}"
            )
        return "\n".join(rows)

    def plot(self, path: str | Path) -> Path:
        """Bar charts of survival, distance, speed, cost of transport and tracking error per condition."""
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError as error:
            raise ImportError("plotting needs matplotlib: pip install 'bh-dyn-env[train]'") from error
        panels = [
            ("survival_rate", "survival rate"),
            ("distance", "distance (m)"),
            ("speed", "forward speed (m/s)"),
            ("cost_of_transport", "cost of transport"),
            ("com_error", "CoM tracking error (m)"),
            ("joint_error", "joint tracking error (rad)"),
        ]
        names = [c.name for c in self.conditions]
        summaries = [c.summary() for c in self.conditions]
        fig, axes = plt.subplots(2, 3, figsize=(15, 7), constrained_layout=True)
        for ax, (key, label) in zip(axes.ravel(), panels, strict=True):
            values = [s[key] if s[key] is not None else math.nan for s in summaries]
            errors = [s.get(f"{key}_std") or 0.0 for s in summaries]
            ax.bar(range(len(names)), values, yerr=errors, color="tab:blue", capsize=3)
            for x in np.flatnonzero(np.isnan(values)):  # no cost of transport below 5 cm of progress
                ax.annotate("n/a", (x, 0), ha="center", va="bottom", fontsize=8)
            ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
            ax.set_title(label)
        axes[0, 0].set_ylim(0, 1.05)  # a rate: all-zero bars would otherwise get an arbitrary axis
        seeds = f"{len(self.seeds)} seed{'s' if len(self.seeds) != 1 else ''}"
        shown = "mean over episodes, bars their population std"
        fig.suptitle(f"{self.policy} on {self.env_id}: {seeds}, up to {self.max_steps} steps; {shown}")
        path = Path(path)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return path


def _run_episode(env: gym.Env, policy: Policy, seed: int, max_steps: int) -> EpisodeResult:
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)  # a policy sampling the space (the random baseline) then acts alike for a seed
    forward = np.asarray(base.biped_spec.forward, dtype=float)
    weight = base.robot_weight
    n_joints = len(info["reference_joints"])
    start = np.array(info["com"])
    energy = com = feet = joints = 0.0
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated) and steps < max_steps:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        energy += info["mechanical_energy"]
        com_sq, feet_sq, joint_sq = info["tracking_error"]
        com += math.sqrt(com_sq)
        feet += math.sqrt(feet_sq / 2)
        joints += math.sqrt(joint_sq / n_joints)
    distance = float((np.asarray(info["com"]) - start) @ forward)
    return EpisodeResult(
        seed=seed,
        survived=not terminated,
        steps=steps,
        distance=distance,
        speed=distance / (steps * base.dt),
        energy=energy,
        cost_of_transport=energy / (weight * distance) if distance > MIN_DISTANCE else None,
        com_error=com / steps,
        feet_error=feet / steps,
        joint_error=joints / steps,
    )


def evaluate(
    policy: Any,
    env_id: str = "bh-dyn-v0",
    conditions: Sequence[Condition] | None = None,
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    max_steps: int = 1000,
    weights: Sequence[float] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    policy_name: str | None = None,
) -> RobustnessReport:
    """Run ``policy`` for each seed under each condition and measure its gait.

    Args:
        policy: An SB3 model, a morl-baselines agent (with ``weights``), a callable obs ->
            action, or a :class:`Baseline` built for each condition's environment.
        env_id: A registered environment of this package (its info carries the measurements).
        conditions: Perturbation conditions; ``default_conditions(env_id)`` by default.
        seeds: One episode per seed and condition; the same distinct non-negative seeds, in
            order, for every condition.
        max_steps: Episode length limit (steps); reaching it counts as survival. The default
            push conditions kick every 2 s: with a limit of 2 s or less no kick acts, they read
            as nominal, and a warning says so.
        weights: Preference weights for a multi-objective agent (not for a :class:`Baseline`):
            one finite non-negative number per objective of the env (else of the agent's
            ``reward_dim``), not all zero.
        env_kwargs: Keyword arguments for every environment (e.g. ``use_reference=False``);
            not ``max_episode_steps`` (``max_steps`` is the limit) nor
            ``terminate_when_unhealthy=False`` (survival is read from the termination), nor a
            keyword that a condition sets otherwise (the rough ground's ``xml_file``).
        policy_name: Name in the report; the policy's class name by default.

    Raises:
        ValueError: Naming the argument, for any of the above; naming the condition, for one
            that cannot run on ``env_id``; naming the space, for a policy with an observation
            or action space (an SB3 model's) of another shape than the env's. All before any
            episode runs.
    """
    env_id = _checked_env_id(env_id)
    if policy_name is not None and not isinstance(policy_name, str):
        raise ValueError(f"policy_name must be a str, got {policy_name!r}")
    conditions = default_conditions(env_id) if conditions is None else tuple(conditions)
    seeds = _checked_seeds(seeds)
    if not (is_integer(max_steps) and max_steps >= 1):
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    max_steps = int(max_steps)
    if weights is not None and isinstance(policy, Baseline):
        raise ValueError(f"weights were given, but the baseline {policy.name!r} takes none")
    env_kwargs = {} if env_kwargs is None else env_kwargs
    check_setup(conditions, env_kwargs)
    results = []
    with contextlib.ExitStack() as open_envs:
        # Every condition's env and policy first: one that cannot run fails before any episode.
        envs = [open_envs.enter_context(_condition_env(env_id, c, env_kwargs, max_steps)) for c in conditions]
        for condition, env in zip(conditions, envs, strict=True):
            _warn_if_never_pushed(env, condition.name, max_steps)
        check_policy(policy, envs[0], env_id)
        checked = None
        if weights is not None:  # as many as the env's objectives, or else the agent's
            dim = getattr(envs[0].unwrapped, "reward_dim", getattr(policy, "reward_dim", None))
            checked = _checked_weights(weights, dim)
        acts = [_make_policy(policy, env, checked) for env in envs]
        for condition, env, act in zip(conditions, envs, acts, strict=True):
            episodes = tuple(_run_episode(env, act, seed, max_steps) for seed in seeds)
            results.append(ConditionResult(condition.name, condition.description, episodes))
    if policy_name is None:
        policy_name = policy.name if isinstance(policy, Baseline) else type(policy).__name__
    given = None if weights is None else tuple(float(w) for w in np.asarray(weights))  # not float32's rounding
    return RobustnessReport(env_id, policy_name, max_steps, seeds, tuple(results), given, dict(env_kwargs))


def _checked_env_id(env_id: object) -> str:
    """``env_id`` itself, or a ValueError for one that is no str (an EnvSpec ran, and the report failed to save)."""
    if not isinstance(env_id, str):
        raise ValueError(f"env_id must be the id of a registered environment, a str, got {env_id!r}")
    return env_id


def _condition_env(env_id: str, condition: Condition, env_kwargs: Mapping[str, Any], max_steps: int) -> gym.Env:
    """The env of one condition, wrapped, or a ValueError naming the condition that cannot be run on ``env_id``."""
    kwargs = {**env_kwargs, **condition.env_kwargs}
    made = None
    try:
        made = gym.make(env_id, max_episode_steps=max_steps, disable_env_checker=True, **kwargs)
        require_measurable(made, env_id)
        env = made if condition.wrap is None else condition.wrap(made)
        if not isinstance(env, gym.Env):
            raise ValueError(f"its wrap returned {env!r}, not an environment")
    except (gym.error.Error, TypeError, ValueError) as error:
        if made is not None:
            made.close()
        raise ValueError(f"condition {condition.name!r} cannot run on {env_id!r} with {kwargs}: {error}") from error
    return env


def check_policy(policy: Any, env: gym.Env, env_id: str) -> None:
    """Refuse a policy with spaces (an SB3 model's) or objectives (a morl-baselines agent's ``reward_dim``)
    other than ``env``'s: it was trained on another setup.

    Raises:
        ValueError: Naming the space that differs and both shapes, or both numbers of objectives.
    """
    for name in ("observation_space", "action_space"):
        expected = getattr(policy, name, None)
        given = getattr(env, name)
        if isinstance(expected, gym.spaces.Box) and expected.shape != given.shape:
            raise _trained_elsewhere(f"the policy's {name} has shape {expected.shape}, {env_id!r}'s {given.shape}")
    objectives, env_objectives = getattr(policy, "reward_dim", None), getattr(env.unwrapped, "reward_dim", None)
    if is_integer(objectives) and is_integer(env_objectives) and objectives != env_objectives:
        raise _trained_elsewhere(f"the policy has {objectives} objectives (reward_dim), {env_id!r} {env_objectives}")


def _trained_elsewhere(problem: str) -> ValueError:
    """The error for a policy whose shapes or objectives are not the env's, which says the likely cause."""
    return ValueError(f"{problem}: was it trained on another environment, or with other env_kwargs?")


def _checked_weights(weights: Any, dim: int | None, name: str = "weights") -> np.ndarray:
    """Preference weights as a float32 vector of ``dim`` (if known) non-negative finite entries, not all zero;
    a ValueError names them as ``name``.

    They are checked as the float32 numbers the agent is given: 1e39 would reach it as inf, and 1e-46 as 0.
    """
    count = "one or more" if dim is None else str(dim)
    refuse_masked(name, weights)
    try:  # any array-like (a list, a NumPy array, a tensor), not a string or mapping NumPy would wrap
        given = None if isinstance(weights, str | bytes | Mapping) else np.asarray(weights)
    except (TypeError, ValueError):
        given = None
    w = None
    if given is not None and given.dtype.kind in "fiu":
        with np.errstate(over="ignore"):  # beyond float32's range: inf, refused below
            w = given.astype(np.float32)
    shape_ok = w is not None and w.ndim == 1 and w.size >= 1 and (dim is None or w.size == dim)
    if not (shape_ok and np.isfinite(w).all() and (w >= 0).all() and w.any()):
        raise ValueError(
            f"{name} must be {count} finite non-negative numbers, not all zero, in float32, got {weights!r}"
        )
    return w


def _warn_if_never_pushed(env: gym.Env, condition: str, max_steps: int) -> None:
    """Warn when an episode ends before any kick of the condition's Push can act: it reads as nominal."""
    pushes = (wrapper for wrapper in wrapper_chain(env) if isinstance(wrapper, Push))
    push = next((push for push in pushes if push.interval_steps >= max_steps), None)
    if push is not None:
        warnings.warn(
            f"condition {condition!r} kicks every {push.interval_steps} steps, but max_steps={max_steps}: "
            f"no kick acts within an episode, so it measures the nominal gait",
            stacklevel=3,  # the caller of evaluate()
        )


def check_setup(conditions: Sequence[Condition], env_kwargs: Mapping[str, Any]) -> None:
    """Refuse conditions and keywords that :func:`evaluate` would run wrongly, before any episode.

    Raises:
        ValueError: If there is no condition, one has a name or description that is no string
            (the name must not be empty), or keywords that are no mapping, two share a name, a
            keyword sets the episode limit or turns termination off, or a condition's keyword
            would replace a different value of ``env_kwargs`` (the rough ground's ``xml_file``).
    """
    _check_env_kwargs("env_kwargs", env_kwargs)
    if not conditions or not all(isinstance(c, Condition) for c in conditions):
        raise ValueError(f"conditions must be one or more Condition, got {conditions!r}")
    for condition in conditions:
        # The report is written after every episode has run: a name it cannot print would lose them.
        if not (isinstance(condition.name, str) and condition.name and isinstance(condition.description, str)):
            raise ValueError(
                f"a condition's name must be a non-empty string and its description a string, got {condition!r}"
            )
        _check_env_kwargs(f"condition {condition.name!r}'s env_kwargs", condition.env_kwargs)
        clashes = sorted(k for k, v in condition.env_kwargs.items() if k in env_kwargs and env_kwargs[k] != v)
        if clashes:
            raise ValueError(
                f"condition {condition.name!r} sets {', '.join(clashes)}, which env_kwargs sets otherwise: "
                "leave the condition out or the keyword"
            )
    names = [c.name for c in conditions]
    if len(set(names)) != len(names):
        raise ValueError(f"condition names must be unique, got {names}")


def require_measurable(env: gym.Env, env_id: str) -> None:
    """Refuse an env whose info and biped spec the measurements cannot read (one not of this package)."""
    if not hasattr(env.unwrapped, "biped_spec"):
        raise ValueError(f"{env_id!r} is not an environment of bh_dyn_env: evaluate needs its info and biped_spec")


def _checked_seeds(seeds: Iterable[int]) -> tuple[int, ...]:
    """``seeds`` as a tuple of distinct non-negative integers (NumPy's too; not bools, floats or a string).

    A set is refused: its order, and so the report's, would be arbitrary.
    """
    ordered = isinstance(seeds, Iterable) and not isinstance(seeds, str | bytes | set | frozenset | Mapping)
    given = tuple(seeds) if ordered else None
    if not given or not all(is_integer(s) and s >= 0 for s in given):
        raise ValueError(f"seeds must be one or more non-negative integers, in order, got {seeds!r}")
    if len(set(given)) != len(given):
        raise ValueError(f"seeds must be distinct, got {seeds!r}")
    return tuple(int(s) for s in given)


def _check_env_kwargs(name: str, kwargs: Mapping[str, Any]) -> None:
    """Refuse keywords that are no mapping, and values for OWN_ENV_KWARGS other than evaluate()'s: its episode
    limit and termination measure survival."""
    if not isinstance(kwargs, Mapping):
        raise ValueError(f"{name} must be a mapping of keyword arguments, got {kwargs!r}")
    if "max_episode_steps" in kwargs:
        raise ValueError(f"{name} must not set max_episode_steps: max_steps is the episode limit")
    if not kwargs.get("terminate_when_unhealthy", True):
        raise ValueError(f"{name} must not set terminate_when_unhealthy=False: survival is read from termination")


def _make_policy(policy: Any, env: gym.Env, weights: Sequence[float] | None) -> Policy:
    return policy.make(env) if isinstance(policy, Baseline) else as_policy(policy, weights)


def _load_sb3(path: str, algo: str) -> Any:
    try:
        import stable_baselines3
    except ImportError as error:
        raise ImportError("loading SB3 models needs the train extra: pip install 'bh-dyn-env[train]'") from error
    algorithm = getattr(stable_baselines3, algo.upper(), None)
    if algorithm is None:
        raise ValueError(f"--algo {algo!r} is neither capql nor a Stable-Baselines3 algorithm")
    try:
        return algorithm.load(path, device="cpu")
    # SB3's, for another file or algorithm; a zip without SB3's data (a CAPQL checkpoint) fails an assert
    except (AssertionError, AttributeError, KeyError, TypeError, ValueError) as error:
        raise ValueError(
            f"{path} is not a {algorithm.__name__} model (is --algo right?): {error}. A CAPQL checkpoint "
            "takes --algo capql --weights ... and a multi-objective --env"
        ) from error


def _load_capql(path: str, env: gym.Env, env_id: str) -> Any:
    """A morl-baselines CAPQL agent for ``env`` with the policy of the checkpoint ``CAPQL.save`` wrote at ``path``.

    The checkpoint holds no hyperparameters: the hidden layers' widths are read from the policy's
    weights, and checked against ``env``'s spaces before anything is built. Only the policy is
    loaded; it is all that ``eval(obs, w)`` runs.
    """
    try:
        from morl_baselines.multi_policy.capql.capql import CAPQL
    except ImportError as error:
        raise ImportError("loading CAPQL checkpoints needs the train extra: pip install 'bh-dyn-env[train]'") from error
    tensors = _policy_tensors(path)
    widths = _hidden_widths(tensors, env.observation_space.shape[0] + env.unwrapped.reward_dim, path, env_id)
    agent = CAPQL(env, net_arch=widths, buffer_size=1, log=False, device="cpu")
    given, expected = set(tensors), set(agent.policy.state_dict())
    if given != expected:
        missing, unexpected = expected - given, given - expected
        differences = [f"lacks {sorted(map(str, missing))}"] if missing else []
        if unexpected:
            differences.append(f"has {sorted(map(str, unexpected))}, which CAPQL's has not")
        raise ValueError(f"{path} is not a CAPQL checkpoint: its policy {' and '.join(differences)}")
    try:
        agent.policy.load_state_dict(tensors)
    except RuntimeError as error:  # sizes: the output layers' follow the action space it was trained on
        raise _trained_elsewhere(f"{path} holds a CAPQL policy for other spaces than {env_id!r}'s ({error})") from error
    return agent


def _policy_tensors(path: str) -> dict[str, Any]:
    """The policy's entries of a CAPQL checkpoint: finite floating-point tensors, read with torch's ``weights_only``
    (tensors and plain containers, no Python objects, so no code in the file runs) and memory-mapped, so that
    the rest of the checkpoint is not read."""
    import torch

    not_checkpoint = f"{path} is not a CAPQL checkpoint (the .tar of morl-baselines' CAPQL.save)"
    if not zipfile.is_zipfile(path):  # torch.save's archive, which memory-mapping needs
        raise ValueError(f"{not_checkpoint}: it is no archive of torch.save")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except pickle.UnpicklingError as error:
        # torch's words for an object it would have to unpickle: "Unsupported global" (2.4 on), "class" (2.3)
        if not re.search(r"Unsupported (global|class)", str(error)):
            detail = str(error).rpartition("WeightsUnpickler error:")[2].strip().split("\n")[0]
            raise ValueError(f"{not_checkpoint}: torch cannot read it ({detail})") from error
        raise ValueError(
            f"{path} holds Python objects beside its tensors, such as the replay memory CAPQL.save keeps "
            "unless save_replay_buffer=False. They are not unpickled here: that would run code from the file "
            "and read the whole memory. Save the agent with save_replay_buffer=False, or load it with "
            "CAPQL.load and call evaluate(agent, weights=...) with weights that sum to 1"
        ) from error
    except Exception as error:  # whatever else torch raises on a file it cannot read: empty, truncated, no archive
        raise ValueError(f"{not_checkpoint}: torch cannot read it ({type(error).__name__}: {error})") from error
    state = checkpoint.get("policy_state_dict") if isinstance(checkpoint, Mapping) else None
    if not isinstance(state, Mapping) or not state:
        raise ValueError(f"{not_checkpoint}: it holds no policy network (policy_state_dict)")
    for name, value in state.items():
        dense = isinstance(value, torch.Tensor) and value.layout == torch.strided and not value.is_meta
        if not (dense and value.is_floating_point()):
            raise ValueError(f"{not_checkpoint}: its policy's {name!r} is no dense floating-point tensor")
        if not torch.isfinite(value).all():
            raise ValueError(f"{path} holds a CAPQL policy with NaN or infinite weights in {name!r}")
    return dict(state)


def _hidden_widths(tensors: Mapping[str, Any], inputs: int, path: str, env_id: str) -> list[int]:
    """The widths of a CAPQL policy's hidden layers (``latent_pi``), each taking the one before it as input
    and the first ``inputs`` numbers: the observation and the weights of ``env_id``."""
    layers = [w for name, w in tensors.items() if str(name).startswith("latent_pi.") and w.ndim == 2]
    if not layers:
        raise ValueError(f"{path} is not a CAPQL checkpoint: its policy has no hidden layers (latent_pi)")
    if layers[0].shape[1] != inputs:
        raise _trained_elsewhere(
            f"{path} holds a CAPQL policy for other spaces than {env_id!r}'s: its first layer takes "
            f"{layers[0].shape[1]} inputs, {env_id!r}'s observation and weights are {inputs}"
        )
    widths = [w.shape[0] for w in layers]
    if min(widths) < 1 or [w.shape[1] for w in layers[1:]] != widths[:-1]:
        raise ValueError(
            f"{path} is not a CAPQL checkpoint: its hidden layers {[tuple(w.shape) for w in layers]} do not chain"
        )
    return widths


def _preference(weights: Sequence[float], env: gym.Env, env_id: str) -> np.ndarray:
    """``--weights`` for a CAPQL policy on ``env``, scaled to sum to 1 as the weights CAPQL trains with do."""
    dim = getattr(env.unwrapped, "reward_dim", None)
    if dim is None:
        raise ValueError(f"--algo capql needs a multi-objective environment (an mo- id), got {env_id!r}")
    _checked_weights(weights, dim, name="--weights")
    given = np.asarray(weights, dtype=np.float64)
    return given / given.sum()


def _json_object(text: str) -> dict[str, Any]:
    """A JSON object from the command line, for argparse (whose message names the option)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not JSON: {error}") from error
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object of keyword arguments, got {text!r}")
    return value


def _writable_outputs(parser: argparse.ArgumentParser, out: Path, overwrite: bool) -> tuple[Path, Path]:
    """The JSON and plot paths in ``out``, made and tried for writing; else the parser's error, which names why."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=out).close()
    except (FileExistsError, NotADirectoryError) as error:
        parser.error(f"--out {out} cannot be a folder: {error}")
    except OSError as error:  # read-only, no permission, a virtual file system
        parser.error(f"--out {out} cannot be written to: {error}")
    json_path, plot_path = out / "robustness.json", out / "robustness.png"
    folders = [path.name for path in (json_path, plot_path) if path.is_dir()]
    if folders:
        parser.error(f"--out {out} holds a folder named {' and '.join(folders)}, where the results would be written")
    earlier = [path.name for path in (json_path, plot_path) if path.exists()]
    if earlier and not overwrite:  # a second policy evaluated into the same folder must not erase the first
        parser.error(
            f"--out {out} holds {' and '.join(earlier)} of an earlier evaluation: "
            "choose another --out, or pass --overwrite to replace them"
        )
    return json_path, plot_path


def main(argv: Sequence[str] | None = None) -> RobustnessReport:
    names = [c.name for c in default_conditions("bh-dyn-v0")]
    parser = argparse.ArgumentParser(
        prog="python -m bh_dyn_env.evaluation",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--policy", default="zero", help="zero, random, hold, or the path of a saved SB3 model or CAPQL checkpoint"
    )
    parser.add_argument("--algo", help="algorithm of a saved policy: an SB3 one (sac, td3, ...) or capql; sac if not "
                        "given", default=argparse.SUPPRESS)  # fmt: skip
    parser.add_argument(
        "--weights", type=float, nargs="+", help="a CAPQL policy's preference, a weight per objective, scaled to sum 1"
    )
    parser.add_argument("--env", default="bh-dyn-v0", help="environment id")
    parser.add_argument(
        "--env-kwargs",
        type=_json_object,
        default={},
        help="keyword arguments of the environment as the policy was trained on, as JSON: '{\"use_reference\": false}'",
    )
    parser.add_argument("--seeds", type=int, default=5, help="episodes per condition, seeds 0..N-1")
    parser.add_argument(
        "--max-steps",
        type=int,
        default=1000,
        help="episode length limit (steps); the push conditions kick every 2 s, so in 2 s of steps or fewer none acts",
    )
    parser.add_argument(
        "--conditions", nargs="+", choices=names, help="conditions to run; all of those for --env if not given"
    )
    parser.add_argument("--out", type=Path, default=Path("robustness"), help="output folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the results of an earlier evaluation in --out"
    )
    args = parser.parse_args(argv)
    for option, value in (("--seeds", args.seeds), ("--max-steps", args.max_steps)):
        if value < 1:
            parser.error(f"{option} must be a positive integer, got {value}")
    algo, weights = getattr(args, "algo", "sac").lower(), None
    if args.policy in BASELINES:
        if hasattr(args, "algo"):
            parser.error(f"--algo {args.algo!r} was given, but the baseline {args.policy!r} is no saved model")
        policy = BASELINES[args.policy]
    elif not Path(args.policy).is_file():
        parser.error(f"--policy {args.policy!r} is neither a baseline ({', '.join(BASELINES)}) nor a file")
    elif algo != "capql":
        try:
            policy = _load_sb3(args.policy, algo)
        except ValueError as error:
            parser.error(str(error))
    if algo == "capql" and args.weights is None:
        parser.error("--algo capql needs --weights, one per objective of --env")
    if algo != "capql" and args.weights is not None:  # an SB3 model or a baseline would ignore them
        parser.error("--weights were given, but only a CAPQL checkpoint (--algo capql) takes them")
    import mo_gymnasium  # noqa: F401  (registers MO-Gymnasium's ids: named, they get the measurability message)

    try:  # an unknown id or keyword, named here rather than in a traceback from gym.make
        probe = gym.make(args.env, **args.env_kwargs)
    except (gym.error.Error, TypeError, ValueError) as error:
        parser.error(f"cannot make --env {args.env!r} with --env-kwargs {json.dumps(args.env_kwargs)}: {error}")
    try:  # an env of another package, or a model trained on another observation: named before --out is made
        require_measurable(probe, args.env)
        if algo == "capql":  # the weights before the checkpoint, which takes longer to read
            weights = _preference(args.weights, probe, args.env)
            policy = _load_capql(args.policy, probe, args.env)  # built for the probe's spaces, which it keeps
        check_policy(policy, probe, args.env)
    except ValueError as error:
        parser.error(str(error))
    finally:
        probe.close()
    available = default_conditions(args.env)
    chosen = args.conditions or [c.name for c in available]
    unavailable = set(chosen) - {c.name for c in available}
    if unavailable:
        parser.error(f"--conditions {', '.join(sorted(unavailable))} not available for {args.env}")
    conditions = [c for c in available if c.name in chosen]
    try:  # keywords evaluate sets itself, or one a condition clashes with: named before --out is made
        check_setup(conditions, args.env_kwargs)
    except ValueError as error:
        parser.error(str(error))
    json_path, plot_path = _writable_outputs(parser, args.out, args.overwrite)  # before the episodes, not after
    try:
        report = evaluate(
            policy, args.env, conditions, range(args.seeds), args.max_steps, weights, env_kwargs=args.env_kwargs
        )
    except ValueError as error:  # anything else evaluate refuses
        parser.error(str(error))
    written = [report.save_json(json_path)]
    print(report.table())
    try:
        written.append(report.plot(plot_path))
    except ImportError as error:  # the environments' own install has no matplotlib; the results stand
        plot_path.unlink(missing_ok=True)  # an overwritten folder must not pair the new JSON with an old plot
        print(f"\nno plot: {error}")
    print(f"\nwrote {' and '.join(map(str, written))}")
    return report


if __name__ == "__main__":
    main()
