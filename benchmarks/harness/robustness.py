"""Robustness and cost of transport of the final policies, measured by ``bh_dyn_env.evaluation``.

A :class:`RobustnessEvaluation` is a final evaluation (``harness.spec.FinalEvaluation``): after
training it runs the trained policy under each perturbation condition, writes the run's full
report (``robustness.json``, ``robustness.png``) and returns a few headline figures for
``metrics.json`` and the summary table. :func:`plot_robustness` sets the arms side by side,
condition by condition, in the experiment's ``robustness.png``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.run import read_json
from harness.spec import Experiment, TrainedPolicy

REPORT, PLOT = "robustness.json", "robustness.png"  # a run's


@dataclass(frozen=True)
class RobustnessEvaluation:
    """Evaluate a trained policy under perturbations, on the environment it trained on.

    The environment is made with the arm's keywords but ``max_episode_steps`` and
    ``terminate_when_unhealthy``: ``max_steps`` limits each episode, and a fall ends it, as
    survival counts.

    Attributes:
        conditions: Names of ``bh_dyn_env.evaluation.default_conditions``; empty: all of them.
        episodes: Episodes per condition (seeds 0..episodes-1, the same for every policy).
        max_steps: Episode length limit; reaching it counts as survival.
    """

    conditions: tuple[str, ...]
    episodes: int
    max_steps: int
    outputs = (REPORT, PLOT)  # written into the run folder

    def __call__(self, policy: TrainedPolicy) -> dict[str, float]:
        from bh_dyn_env.evaluation import evaluate

        arm = policy.arm
        report = evaluate(
            policy.model,
            env_id=arm.env_id,
            conditions=chosen_conditions(self.conditions, arm.env_id),
            seeds=range(self.episodes),
            max_steps=self.max_steps,
            weights=policy.weights,
            env_kwargs=evaluated_env_kwargs(arm.env_kwargs),
            policy_name=f"{arm.label}, seed {policy.seed}",
        )
        if policy.directory is not None:
            report.save_json(policy.directory / REPORT)
            report.plot(policy.directory / PLOT)
        return headline(report.to_dict()["conditions"])


def evaluated_env_kwargs(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """An arm's env keywords for its evaluation: its episode limit and termination shape training only."""
    from bh_dyn_env.evaluation import OWN_ENV_KWARGS

    return {key: value for key, value in env_kwargs.items() if key not in OWN_ENV_KWARGS}


def chosen_conditions(names: Sequence[str], env_id: str) -> list:
    """The conditions of ``bh_dyn_env.evaluation.default_conditions(env_id)`` named; all if none are."""
    from bh_dyn_env.evaluation import default_conditions

    return [c for c in default_conditions(env_id) if not names or c.name in names]


def headline(conditions: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """Nominal gait figures, and survival under the perturbations (mean and worst)."""
    nominal = conditions["nominal"]["summary"] if "nominal" in conditions else {}
    perturbed = [c["summary"]["survival_rate"] for name, c in conditions.items() if name != "nominal"]

    def value(key: str) -> float:
        found = nominal.get(key)
        return math.nan if found is None else float(found)

    return {
        "nominal_survival": value("survival_rate"),
        "nominal_speed": value("speed"),
        "nominal_cot": value("cost_of_transport"),
        "nominal_cot_episodes": value("cost_of_transport_episodes"),  # those of 5 cm of progress, which it averages
        "nominal_joint_error": value("joint_error"),
        "perturbed_survival": float(np.mean(perturbed)) if perturbed else math.nan,
        "worst_survival": float(np.min(perturbed)) if perturbed else math.nan,
    }


PANELS = (
    ("survival_rate", "survival rate"),
    ("speed", "forward speed (m/s)"),
    ("cost_of_transport", "cost of transport"),
    ("joint_error", "joint tracking error (rad)"),
)


def plot_robustness(experiment: Experiment, pyplot: Any) -> Path | None:
    """Arms side by side per condition, mean over seeds with min-max bars; None if no run has a
    report (and an earlier plot, of runs since trained on, is removed)."""
    reports = {
        arm.name: [read_json(experiment.run_dir(arm, seed) / REPORT) for seed in experiment.seeds]
        for arm in experiment.arms
    }
    reports = {name: [r for r in runs if r is not None] for name, runs in reports.items()}
    path = experiment.directory / PLOT
    if not any(reports.values()):
        path.unlink(missing_ok=True)
        return None
    conditions = _condition_names(reports)
    fig, axes = pyplot.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 4.5), constrained_layout=True)
    width = 0.8 / len(experiment.arms)
    for ax, (key, label) in zip(axes, PANELS, strict=True):
        for i, arm in enumerate(experiment.arms):
            values = np.array([[_figure(r, c, key) for c in conditions] for r in reports[arm.name]])
            if values.size == 0:
                continue
            x = np.arange(len(conditions)) + (i - (len(experiment.arms) - 1) / 2) * width
            mean, low, high = _mean_and_range(values)
            ax.bar(x, mean, width, yerr=[mean - low, high - mean], capsize=2, label=arm.label, color=f"C{i}")
            for column in np.flatnonzero(np.isnan(mean)):  # no cost of transport below 5 cm of progress
                ax.annotate("n/a", (x[column], 0), ha="center", va="bottom", fontsize=7)
        ax.set_xticks(range(len(conditions)), conditions, rotation=45, ha="right", fontsize=8)
        ax.set_title(label)
    axes[0].set_ylim(0, 1.05)  # a rate: all-zero bars would otherwise get an arbitrary axis
    axes[0].legend(fontsize=8)
    fig.suptitle(
        f"{experiment.title}: final policies under perturbations ({experiment.preset} preset); "
        "mean over seeds, bars from the lowest seed to the highest"
    )
    fig.savefig(path, dpi=100)
    pyplot.close(fig)
    return path


def _mean_and_range(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column mean, min and max over seeds, ignoring NaN; NaN where no seed has a value (no CoT)."""
    defined = np.isfinite(values).any(axis=0)
    mean, low, high = (np.full(values.shape[1], np.nan) for _ in range(3))
    columns = values[:, defined]
    mean[defined] = np.nanmean(columns, axis=0)
    low[defined] = np.nanmin(columns, axis=0)
    high[defined] = np.nanmax(columns, axis=0)
    return mean, low, high


def _condition_names(reports: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[str]:
    names: list[str] = []
    for runs in reports.values():
        for report in runs:
            names += [name for name in report["conditions"] if name not in names]
    return names


def _figure(report: Mapping[str, Any], condition: str, key: str) -> float:
    summary = report["conditions"].get(condition, {}).get("summary", {})
    value = summary.get(key)
    return math.nan if value is None else float(value)
