"""Evaluation on the vector objectives through morl-baselines' own utilities.

CAPQL is evaluated once per weight vector (``policy_evaluation_mo``), which yields an
approximate Pareto front; a single-objective arm acts without weights and yields one point.
Hypervolume, expected utility and cardinality come from ``morl_baselines.common``, of the
non-dominated points (``filter_pareto_dominated``), with morl-baselines' own indicator code. The
points are undiscounted vector returns, which the reference point (floors x episode cap) bounds;
morl-baselines' CAPQL logs its ``eval/hypervolume`` of discounted returns, which are not comparable.
"""

from __future__ import annotations

import inspect
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

from harness.config import FrontConfig
from harness.spec import FrontSpec

# Objectives of the multi-objective environments the scripts know: names, and a per-step floor
# that no reasonable policy goes below with the default reward weights. The default hypervolume
# reference point is the floor times the evaluation's episode cap. mo-bh-dyn-v0 (each objective
# carries a third of survive + control, at least (0 - 1.4) / 3 per step): forward -10.5 (1 m/s
# backwards), robustness -15 (joints about 1 rad off the reference), efficiency -0.5.
# mo-humanoid-lipm-v0 has the same objectives and weights. mo-humanoid-v4 adds the healthy
# reward 5 to both of its objectives, which keeps each above 0.
BIPED_OBJECTIVES = (("forward", -10.5), ("robustness", -15.0), ("efficiency", -0.5))
KNOWN_OBJECTIVES: dict[str, tuple[tuple[str, float], ...]] = {
    "mo-bh-dyn-v0": BIPED_OBJECTIVES,
    "mo-humanoid-lipm-v0": BIPED_OBJECTIVES,
    "mo-humanoid-v4": (("forward", 0.0), ("control", 0.0)),
}


# Keywords that move each environment's objectives: the floors above hold for their default values only.
BIPED_REWARD_SCALES = (
    "forward_reward_weight", "healthy_reward", "robustness_reward_weight", "com_tracking_weight",
    "feet_tracking_weight", "joint_tracking_weight", "efficiency_reward_weight", "ctrl_cost_weight",
)  # fmt: skip
REWARD_SCALES: dict[str, tuple[str, ...]] = {
    "mo-bh-dyn-v0": BIPED_REWARD_SCALES,
    "mo-humanoid-lipm-v0": BIPED_REWARD_SCALES,
    # MO-Gymnasium's vector is x_velocity and 10 x the control cost, each plus the healthy reward (which
    # only terminate_when_unhealthy keeps paid after a fall): forward_reward_weight does not enter it.
    "mo-humanoid-v4": ("healthy_reward", "ctrl_cost_weight", "terminate_when_unhealthy"),
}


def resolve_front(
    config: FrontConfig, env_id: str, reward_dim: int, env_kwargs: Mapping[str, Any] | None = None
) -> FrontSpec:
    """The evaluation settings for ``env_id`` made with ``env_kwargs``: weights, reference point and objective names."""
    known = KNOWN_OBJECTIVES.get(env_id)
    counts = {"front.eu_weights": config.eu_weights}
    if not config.weights:  # explicit weights replace the spaced ones
        counts["front.n_weights"] = config.n_weights
    for option, count in counts.items():
        if count < reward_dim:  # pymoo's Riesz energy method fails with an AttributeError below that
            raise ValueError(f"{option} ({count}) must be at least the number of objectives ({reward_dim})")
    weights = config.parsed_weights(reward_dim) if config.weights else _spaced(reward_dim, config.n_weights)
    if config.ref_point is not None:
        if len(config.ref_point) != reward_dim:
            raise ValueError(
                f"front.ref_point has {len(config.ref_point)} values, {env_id} has {reward_dim} objectives"
            )
        ref_point = tuple(config.ref_point)
    elif known is not None:
        rescaled = _rescaling(env_id, env_kwargs or {})
        if rescaled:  # the floors would not bound the returns: front points below them add no hypervolume
            raise ValueError(
                f"front.ref_point is needed: the default reference point holds for {env_id}'s default reward "
                f"weights, and env_kwargs sets {', '.join(rescaled)}"
            )
        ref_point = tuple(floor * config.max_episode_steps for _, floor in known)
    else:
        raise ValueError(f"front.ref_point is needed: no default reference point is known for {env_id}")
    names = tuple(name for name, _ in known) if known else tuple(f"objective {i}" for i in range(reward_dim))
    eu_weights = _spaced(reward_dim, config.eu_weights)
    return FrontSpec(weights, config.episodes, config.max_episode_steps, eu_weights, ref_point, names)


def _rescaling(env_id: str, env_kwargs: Mapping[str, Any]) -> list[str]:
    """The keywords of ``env_id``'s REWARD_SCALES that ``env_kwargs`` sets to other values than its defaults."""
    spec = gym.spec(env_id)
    defaults = {}
    for cls in inspect.getmro(load_env_creator(spec.entry_point)):  # the MO classes take their bases' keywords
        parameters = inspect.signature(cls.__init__).parameters.values() if "__init__" in vars(cls) else ()
        defaults = {p.name: p.default for p in parameters if p.default is not p.empty} | defaults
    defaults |= spec.kwargs
    return [key for key in REWARD_SCALES[env_id] if key in env_kwargs and env_kwargs[key] != defaults.get(key)]


def _spaced(dim: int, n: int) -> tuple[tuple[float, ...], ...]:
    """morl-baselines' equally spaced weights (pymoo's Riesz energy; seconds for 50 in 3-D, so done once)."""
    from morl_baselines.common.weights import equally_spaced_weights

    return tuple(tuple(float(x) for x in w) for w in equally_spaced_weights(dim, n))


def check_cost(spec: FrontSpec, config: FrontConfig, steps_between: float, multi_objective_arms: bool) -> None:
    """Refuse an evaluation whose worst case exceeds ``max_cost`` evaluation steps per training step, with
    ``steps_between`` training steps per evaluation on average."""
    points = len(spec.weights) if multi_objective_arms else 1
    worst = points * spec.episodes * spec.max_episode_steps
    if worst > config.max_cost * steps_between:
        raise ValueError(
            f"the front evaluation may take {worst} steps ({points} points x {spec.episodes} episodes x "
            f"{spec.max_episode_steps} steps) every {steps_between:,.0f} training steps on average (one every "
            "budget.eval_every chunks, and one after the last), more than front.max_cost "
            f"({config.max_cost}) per training step: lower front.n_weights, front.episodes or "
            "front.max_episode_steps, or raise budget.eval_every or front.max_cost"
        )


@dataclass(frozen=True)
class FrontPoint:
    """One evaluated policy: its weights (``None`` for a single-objective arm) and mean vector return."""

    weights: tuple[float, ...] | None
    values: tuple[float, ...]
    on_front: bool


@dataclass(frozen=True)
class FrontResult:
    """The points of one evaluation and the indicators of their non-dominated subset."""

    points: tuple[FrontPoint, ...]
    hypervolume: float
    expected_utility: float
    cardinality: int
    seconds: float


class SingleObjectivePolicy:
    """An SB3 model in the shape morl-baselines' evaluation expects: ``eval(obs, w)`` and ``gamma``.

    The weights are ignored: the policy was trained on one fixed scalarization.
    """

    def __init__(self, model: Any) -> None:
        self._model = model
        self.gamma = model.gamma

    def eval(self, obs: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        return self._model.predict(obs, deterministic=True)[0]


def _check_finite_returns(returns: list[tuple[tuple[float, ...] | None, np.ndarray]], vectors: np.ndarray) -> None:
    """Refuse NaN or infinite returns: morl-baselines' filter drops a NaN point without a word, and an
    infinite one makes the hypervolume inf and the expected utility NaN."""
    bad = np.flatnonzero(~np.isfinite(vectors).all(axis=1))
    if bad.size:
        named = "; ".join(f"{_policy_name(returns[i][0])}: {vectors[i].tolist()}" for i in bad)
        raise ValueError(f"the evaluation returned non-finite vector returns ({named}); the rewards must be finite")


def _policy_name(weights: tuple[float, ...] | None) -> str:
    return "the single-objective policy" if weights is None else f"weights {list(weights)}"


class FrontEvaluator:
    """Evaluates policies on the vector objectives, always from the same start states.

    Args:
        spec: Weights, episodes, episode cap and indicator settings.
        make_env: Builds the multi-objective evaluation environment (episodes capped).
        seed: Seeds the first reset of every evaluation, so successive evaluations compare
            the policies on the same start states.
    """

    def __init__(self, spec: FrontSpec, make_env: Callable[[], gym.Env], seed: int) -> None:
        self.spec = spec
        self._env = make_env()
        self._seed = seed
        dim = len(spec.ref_point)
        self._eu_weights = [np.asarray(w) for w in spec.eu_weights]
        self._uniform = np.full(dim, 1.0 / dim, dtype=np.float32)
        self._warned_ref_point = False

    def __call__(self, agent: Any, multi_objective: bool) -> FrontResult:
        """Evaluate a morl-baselines agent over the weights, or an SB3 model at one point."""
        from morl_baselines.common.evaluation import policy_evaluation_mo

        start = time.perf_counter()
        self._env.reset(seed=self._seed)
        if multi_objective:
            policies = [(tuple(w), agent, np.asarray(w, dtype=np.float32)) for w in self.spec.weights]
        else:
            policies = [(None, SingleObjectivePolicy(agent), self._uniform)]
        returns = [
            (weights, policy_evaluation_mo(policy, self._env, w, rep=self.spec.episodes)[2])
            for weights, policy, w in policies
        ]
        return self._indicators(returns, time.perf_counter() - start)

    def _indicators(self, returns: list[tuple[tuple[float, ...] | None, np.ndarray]], seconds: float) -> FrontResult:
        from morl_baselines.common.pareto import get_non_pareto_dominated_inds
        from morl_baselines.common.performance_indicators import cardinality, expected_utility, hypervolume

        vectors = np.array([values for _, values in returns], dtype=float)
        _check_finite_returns(returns, vectors)
        self._warn_if_below_ref_point(vectors)
        # The mask behind morl-baselines' filter_pareto_dominated, which takes a lone point as is.
        on_front = get_non_pareto_dominated_inds(vectors) if len(vectors) > 1 else np.ones(1, dtype=bool)
        front = list(vectors[on_front])
        points = tuple(
            FrontPoint(weights, tuple(float(v) for v in values), bool(on_front[index]))
            for index, (weights, values) in enumerate(returns)
        )
        return FrontResult(
            points=points,
            hypervolume=float(hypervolume(np.asarray(self.spec.ref_point), front)),
            expected_utility=float(expected_utility(front, weights_set=self._eu_weights)),
            cardinality=int(cardinality(front)),
            seconds=seconds,
        )

    def _warn_if_below_ref_point(self, vectors: np.ndarray) -> None:
        """Warn, once, of points that do not strictly dominate the reference point: they add no hypervolume,
        which a given ``front.ref_point`` above the returns would make 0 in every evaluation, without a word."""
        outside = ~(vectors > np.asarray(self.spec.ref_point)).all(axis=1)
        if outside.any() and not self._warned_ref_point:
            self._warned_ref_point = True
            warnings.warn(
                f"front points {vectors[outside].round(3).tolist()} do not dominate the reference point "
                f"{list(self.spec.ref_point)}, so they add no hypervolume; a front.ref_point must lie below every "
                "return",
                stacklevel=3,
            )

    def close(self) -> None:
        self._env.close()
