"""The experiment's results from its runs' logs: plots, metrics.json, and the summary table.

Everything here is computed from the files the runs wrote, so a report can be rebuilt at any
time (``--resume`` on a finished experiment does so) and equals for equal logs.

- ``curves.png``: the paper's four panels (average episode length, average episodic reward,
  actor loss, critic loss); per arm the mean over seeds, shaded between the seeds' min and max.
- ``reward_terms.png``: every reward term (and diagnostic) per episode, likewise.
- ``pareto.png``: the last evaluation's points on the vector objectives (pairwise), and the
  hypervolume over training, for experiments that evaluate on them.
- ``metrics.json`` and ``summary.md``: final figures per run and their mean and sample standard
  deviation over seeds.
"""

from __future__ import annotations

import itertools
import json
import math
import statistics
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.envs import AVERAGED_INFO, DIAGNOSTIC_UNITS
from harness.logger import EPISODE_FIELDS, EPISODES_CSV, EVALS_CSV, FRONTS_CSV, LOSSES_CSV, rows_of
from harness.robustness import plot_robustness
from harness.run import FINAL, read_json
from harness.spec import ArmSpec, Experiment

PANELS = (
    ("length", "average episode length (steps)", "episodes"),
    ("return", "average episodic reward", "episodes"),
    ("actor_loss", "actor loss", "losses"),
    ("critic_loss", "critic loss", "losses"),
)


@dataclass
class RunData:
    """One run's logs as read back from its folder."""

    arm: ArmSpec
    seed: int
    status: str
    steps: int
    episodes: list[dict[str, Any]] = field(default_factory=list)
    losses: list[dict[str, Any]] = field(default_factory=list)
    evals: list[dict[str, Any]] = field(default_factory=list)
    fronts: list[dict[str, Any]] = field(default_factory=list)
    timing: dict[str, Any] = field(default_factory=dict)
    final: dict[str, Any] = field(default_factory=dict)

    def complete_episodes(self) -> list[dict[str, Any]]:
        """Episodes of the task (not those cut short by a reset of the learner)."""
        return [e for e in self.episodes if e["end"] != "cut"]


def load_run(experiment: Experiment, arm: ArmSpec, seed: int) -> RunData:
    folder = experiment.run_dir(arm, seed)
    status = read_json(folder / "status.json") or {"status": "not started", "steps": 0}
    return RunData(
        arm=arm,
        seed=seed,
        status=status["status"],
        steps=int(status["steps"]),
        episodes=list(rows_of(folder / EPISODES_CSV)),
        losses=list(rows_of(folder / LOSSES_CSV)),
        evals=list(rows_of(folder / EVALS_CSV)),
        fronts=list(rows_of(folder / FRONTS_CSV)),
        timing=read_json(folder / "timing.json") or {},
        final=read_json(folder / FINAL) or {},
    )


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def _window(run: RunData, rows: Sequence[Mapping[str, Any]], share: float) -> list[Mapping[str, Any]]:
    """Rows in the last ``share`` of the run's own steps."""
    start = run.steps * (1.0 - share)
    return [row for row in rows if start < row["step"] <= run.steps]


def run_metrics(run: RunData, final_window: float) -> dict[str, Any]:
    """Final figures of one run: its last steps' episodes and losses, its last evaluation."""
    episodes = _window(run, run.complete_episodes(), final_window)
    losses = _window(run, run.losses, final_window)
    metrics: dict[str, Any] = {
        "status": run.status,
        "steps": run.steps,
        "episodes": len(run.complete_episodes()),
        "final_episodes": len(episodes),  # those the final figures average
        "episode_length": _mean([e["length"] for e in episodes]),
        "episodic_reward": _mean([e["return"] for e in episodes]),
    }
    for name in ("actor_loss", "critic_loss"):
        metrics[name] = _mean([row[name] for row in losses if row.get(name) not in ("", None)])
    terms = sorted({key for e in run.episodes for key in e if key not in EPISODE_FIELDS})
    metrics["episode_terms"] = {term: _mean([e[term] for e in episodes if e.get(term) != ""]) for term in terms}
    if run.evals:
        last = run.evals[-1]
        step = last["step"]
        metrics.update(
            eval_step=int(step),
            hypervolume=last["hypervolume"],
            expected_utility=last["expected_utility"],
            cardinality=int(last["cardinality"]),
            front=[_objectives(p) for p in run.fronts if p["step"] == step and int(p["on_front"])],
        )
    metrics["timing"] = run.timing
    metrics["final"] = run.final
    return metrics


def _objectives(point: Mapping[str, Any]) -> list[float]:
    return [point[k] for k in sorted((k for k in point if k.startswith("objective_")), key=lambda k: int(k[10:]))]


def _spread(values: Sequence[float]) -> dict[str, float | int | None]:
    """Mean and sample std (n - 1 in the denominator; None for one value) of the finite values, and how many."""
    finite = [v for v in values if isinstance(v, int | float) and math.isfinite(v)]
    if not finite:
        return {"mean": None, "std": None, "n": 0}
    std = statistics.stdev(finite) if len(finite) > 1 else None
    return {"mean": statistics.fmean(finite), "std": std, "n": len(finite)}


SUMMARY_METRICS = (
    "steps",
    "episode_length",
    "episodic_reward",
    "actor_loss",
    "critic_loss",
    "hypervolume",
    "expected_utility",
)


def arm_summary(per_seed: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    """Mean and std over seeds of every scalar final figure, final evaluations included."""
    runs = list(per_seed.values())
    summary = {name: _spread([m.get(name, math.nan) for m in runs]) for name in SUMMARY_METRICS}
    summary["wall_seconds"] = _spread([m["timing"].get("wall_seconds", math.nan) for m in runs])
    summary["eval_share"] = _spread([m["timing"].get("eval_share", math.nan) for m in runs])
    terms = sorted({t for m in runs for t in m["episode_terms"]})
    summary["episode_terms"] = {t: _spread([m["episode_terms"].get(t, math.nan) for m in runs]) for t in terms}
    finals = sorted({(e, k) for m in runs for e, values in m["final"].items() for k in values})
    summary["final"] = {f"{e}.{k}": _spread([m["final"].get(e, {}).get(k, math.nan) for m in runs]) for e, k in finals}
    return summary


@dataclass
class Report:
    """What :func:`write_report` produced."""

    metrics: dict[str, Any]
    table: str
    files: list[Path]


def write_report(experiment: Experiment) -> Report:
    """Read every run's logs and write the experiment's plots, metrics.json and summary.md."""
    runs = {arm.name: [load_run(experiment, arm, seed) for seed in experiment.seeds] for arm in experiment.arms}
    per_seed = {
        name: {run.seed: run_metrics(run, experiment.final_window) for run in arm_runs}
        for name, arm_runs in runs.items()
    }
    metrics = {
        "experiment": experiment.name,
        "title": experiment.title,
        "preset": experiment.preset,
        "directory": str(experiment.directory),
        "steps_per_run": experiment.total_steps,
        "final_window": experiment.final_window,
        "objectives": list(experiment.front.objective_names) if experiment.front else None,
        "ref_point": list(experiment.front.ref_point) if experiment.front else None,
        "complete": all(m["status"] == "finished" for seeds in per_seed.values() for m in seeds.values()),
        "arms": {
            arm.name: {
                "label": arm.label,
                "algo": arm.algo,
                "env_id": arm.env_id,
                "summary": arm_summary(per_seed[arm.name]),
                "seeds": {str(seed): m for seed, m in per_seed[arm.name].items()},
            }
            for arm in experiment.arms
        },
        "config": experiment.config,
    }
    directory = experiment.directory
    (directory / "metrics.json").write_text(json.dumps(_json_ready(metrics), indent=2))
    table = summary_table(experiment, metrics)
    (directory / "summary.md").write_text(table + "\n")
    files = [directory / "metrics.json", directory / "summary.md"]
    files += plot_all(experiment, runs)
    return Report(metrics, table, files)


def _json_ready(value: Any) -> Any:
    """NaN and inf become null: JSON has no number for them."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _cell(spread: Mapping[str, Any], seeds: int, digits: int = 4) -> str:
    """Mean ± sample std over the seeds that have the figure, and how many those are when not all."""
    if not spread["n"]:
        return "n/a"
    text = f"{spread['mean']:.{digits}g}"
    if spread["n"] > 1:
        text += f" ± {spread['std']:.2g}"
    return text if spread["n"] >= seeds else f"{text} ({spread['n']} of {seeds} seeds)"


def count(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1: "1 seed", "3 seeds"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _in_minutes(seconds: Mapping[str, Any]) -> dict[str, Any]:
    """A spread of seconds in minutes; a run without timing (not started, or failed) has none."""
    return {k: v / 60 if k != "n" and v is not None else v for k, v in seconds.items()}


def summary_table(experiment: Experiment, metrics: Mapping[str, Any]) -> str:
    """A Markdown table: per arm the final figures, mean ± sample std over seeds."""
    finals = sorted({k for arm in metrics["arms"].values() for k in arm["summary"]["final"]})
    # Each column's figure comes from its own part of the run: say which.
    sources = [f"episodes and losses over the last {experiment.final_window:.0%} of each run"]
    if experiment.front is not None:
        sources.append("the front's figures at the last evaluation")
    for evaluation in sorted({name.split(".")[0] for name in finals}):
        sources.append(f"{evaluation}.* of the final policy")
    lines = [
        f"{experiment.title} ({experiment.preset} preset, {count(len(experiment.seeds), 'seed')}, "
        f"{experiment.total_steps:,} steps per run; {'; '.join(sources)}; mean ± sample std over seeds)",
        "",
    ]
    header = ["arm", "env", "runs done", "steps", "episode length", "episodic reward", "actor loss", "critic loss"]
    if experiment.front is not None:
        header += ["hypervolume", "expected utility"]
    header += [*finals, "wall (min)"]
    if experiment.front is not None:
        header.append("eval share")
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    seeds = len(experiment.seeds)
    for arm in experiment.arms:
        entry = metrics["arms"][arm.name]
        summary = entry["summary"]
        done = sum(1 for m in entry["seeds"].values() if m["status"] == "finished")
        row = [arm.name, arm.env_id, f"{done}/{seeds}", _cell(summary["steps"], seeds, 6)]
        row += [_cell(summary[k], seeds) for k in ("episode_length", "episodic_reward", "actor_loss", "critic_loss")]
        if experiment.front is not None:
            row += [_cell(summary["hypervolume"], seeds), _cell(summary["expected_utility"], seeds)]
        row += [_cell(summary["final"].get(k, {"n": 0}), seeds) for k in finals]
        row.append(_cell(_in_minutes(summary["wall_seconds"]), seeds, 3))
        if experiment.front is not None:
            share = summary["eval_share"]
            row.append(f"{share['mean']:.1%}" if share["n"] else "n/a")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def binned(steps: Sequence[float], values: Sequence[float], edges: np.ndarray) -> np.ndarray:
    """Mean of the values whose step falls in each bin ``(edges[i], edges[i + 1]]``; NaN where none does."""
    steps, values = np.asarray(steps, dtype=float), np.asarray(values, dtype=float)
    result = np.full(len(edges) - 1, np.nan)
    index = np.searchsorted(edges, steps, side="left") - 1
    for i in range(len(result)):
        chosen = values[index == i]
        chosen = chosen[np.isfinite(chosen)]
        if chosen.size:
            result[i] = chosen.mean()
    return result


def _series(runs: Sequence[RunData], key: str, source: str, edges: np.ndarray) -> np.ndarray:
    """Binned curves, one row per seed."""
    curves = []
    for run in runs:
        rows = run.complete_episodes() if source == "episodes" else run.losses
        rows = [r for r in rows if r.get(key) not in ("", None)]
        curves.append(binned([r["step"] for r in rows], [r[key] for r in rows], edges))
    return np.array(curves)


def _draw(ax, x: np.ndarray, curves: np.ndarray, label: str, color: str) -> None:
    """Mean over seeds, shaded between the seeds' min and max (bins with no data left out)."""
    if not curves.size or np.isnan(curves).all():
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # bins where no seed has data stay NaN
        mean, low, high = np.nanmean(curves, 0), np.nanmin(curves, 0), np.nanmax(curves, 0)
    known = np.isfinite(mean)  # joined across empty bins: long episodes leave bins without an end
    marker = "o" if known.sum() <= 20 else None
    ax.plot(x[known], mean[known], label=label, color=color, marker=marker, markersize=3)
    if len(curves) > 1:
        ax.fill_between(x[known], low[known], high[known], color=color, alpha=0.2, linewidth=0)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_all(experiment: Experiment, runs: Mapping[str, list[RunData]]) -> list[Path]:
    files = [plot_curves(experiment, runs), plot_terms(experiment, runs)]
    if experiment.front is not None and any(r.evals for arm_runs in runs.values() for r in arm_runs):
        files.append(plot_pareto(experiment, runs))
    robustness = plot_robustness(experiment, _pyplot())
    if robustness is not None:
        files.append(robustness)
    return files


def _colors(experiment: Experiment) -> dict[str, str]:
    return {arm.name: f"C{i}" for i, arm in enumerate(experiment.arms)}


def _subtitle(experiment: Experiment, shown: str = "mean over seeds, min-max band") -> str:
    return f"{experiment.title}\n{experiment.preset} preset, seeds {list(experiment.seeds)}: {shown}"


def plot_curves(experiment: Experiment, runs: Mapping[str, list[RunData]]) -> Path:
    """The paper's four panels, arms overlaid."""
    plt = _pyplot()
    edges = np.linspace(0, experiment.total_steps, experiment.plot_points + 1)
    x = edges[1:]
    colors = _colors(experiment)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    for ax, (key, title, source) in zip(axes.ravel(), PANELS, strict=True):
        for arm in experiment.arms:
            _draw(ax, x, _series(runs[arm.name], key, source, edges), arm.label, colors[arm.name])
        ax.set_title(title)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.suptitle(_subtitle(experiment))
    path = experiment.directory / "curves.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_terms(experiment: Experiment, runs: Mapping[str, list[RunData]]) -> Path:
    """Every reward term and diagnostic per episode, arms overlaid."""
    plt = _pyplot()
    terms = sorted(
        {k for arm_runs in runs.values() for r in arm_runs for e in r.episodes for k in e} - set(EPISODE_FIELDS)
    )
    edges = np.linspace(0, experiment.total_steps, experiment.plot_points + 1)
    columns = 3
    rows = max(1, math.ceil(len(terms) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(15, 3.6 * rows), constrained_layout=True, squeeze=False)
    colors = _colors(experiment)
    for ax, term in itertools.zip_longest(axes.ravel(), terms):
        if term is None:
            ax.set_visible(False)
            continue
        for arm in experiment.arms:
            _draw(ax, edges[1:], _series(runs[arm.name], term, "episodes", edges), arm.label, colors[arm.name])
        ax.set_title(_term_title(experiment, term))
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    if terms:
        axes[0, 0].legend(fontsize=8)
    fig.suptitle(_subtitle(experiment))
    path = experiment.directory / "reward_terms.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _term_title(experiment: Experiment, term: str) -> str:
    if term.startswith("objective_") and experiment.front is not None:
        return f"objective {experiment.front.objective_names[int(term[10:])]} per episode"
    if term.startswith("reward_"):
        return f"{term} per episode"
    averaged = any(term.startswith(f"{name}_") for name in AVERAGED_INFO)
    unit = f", {DIAGNOSTIC_UNITS[term]}" if term in DIAGNOSTIC_UNITS else ""
    return f"{term} (episode {'mean' if averaged else 'sum'}{unit})"


def plot_pareto(experiment: Experiment, runs: Mapping[str, list[RunData]]) -> Path:
    """The last evaluation's points, pairwise on the objectives, and the hypervolume over training."""
    plt = _pyplot()
    names = experiment.front.objective_names
    pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = plt.subplots(1, len(pairs) + 1, figsize=(5 * (len(pairs) + 1), 4.5), constrained_layout=True)
    colors = _colors(experiment)
    markers = itertools.cycle("os^Dv*")
    for arm in experiment.arms:
        marker = next(markers)
        for run in runs[arm.name]:
            if not run.evals:
                continue
            step = run.evals[-1]["step"]
            points = [p for p in run.fronts if p["step"] == step]
            values = np.array([_objectives(p) for p in points])
            on = np.array([bool(int(p["on_front"])) for p in points])
            label = f"{arm.label}" if run.seed == experiment.seeds[0] else None
            for ax, (i, j) in zip(axes, pairs, strict=False):
                ax.scatter(values[on, i], values[on, j], color=colors[arm.name], marker=marker, label=label, s=40)
                if (~on).any():
                    ax.scatter(values[~on, i], values[~on, j], facecolors="none", edgecolors=colors[arm.name],
                               marker=marker, alpha=0.5, s=30)  # fmt: skip
    for ax, (i, j) in zip(axes, pairs, strict=False):
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
    # Dominance within each run: its front is what its hypervolume counts; runs are not pooled.
    axes[0].legend(fontsize=8, title="filled: on its run's front\nhollow: dominated in its run")
    _plot_hypervolume(axes[-1], experiment, runs, colors)
    shown = f"each run's vector returns at its last evaluation; ref point {experiment.front.ref_point}"
    fig.suptitle(_subtitle(experiment, shown))
    path = experiment.directory / "pareto.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_hypervolume(ax, experiment: Experiment, runs: Mapping[str, list[RunData]], colors: Mapping[str, str]) -> None:
    for arm in experiment.arms:
        steps = sorted({row["step"] for run in runs[arm.name] for row in run.evals})
        if not steps:
            continue
        curves = np.array(
            [
                [next((r["hypervolume"] for r in run.evals if r["step"] == s), np.nan) for s in steps]
                for run in runs[arm.name]
            ]
        )
        _draw(ax, np.array(steps), curves, arm.label, colors[arm.name])
    ax.set_title("hypervolume (mean over seeds, min-max band)")
    ax.set_xlabel("environment steps")
    ax.grid(alpha=0.3)
