"""One run's logs: CSV files, TensorBoard and W&B, kept free of duplicates across resumes.

Every record carries the global environment step. On resume from a checkpoint taken at step
``S`` the CSV files keep their rows up to ``S`` (the episode log: the episodes the checkpoint had
counted, as an episode cut by a reset right after it ends at ``S`` too), TensorBoard hides its events after ``S``
(``purge_step``), and W&B receives the history up to ``S`` again: W&B cannot resume an offline
run (wandb/wandb#2423), so a resumed run is a fresh offline run under the same id that replays
the kept history and replaces the superseded offline folder; an online run is resumed by id, and
steps the server already holds are not sent twice.
"""

from __future__ import annotations

import csv
import os
import shutil
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.spec import ArmSpec, Experiment

# Keys of the paper's panels and of the other charts, grouped as CleanRL groups them.
EPISODE_LENGTH = "charts/episodic_length"
EPISODE_RETURN = "charts/episodic_return"
AVG_EPISODE_LENGTH = "charts/avg_episodic_length"
AVG_EPISODE_RETURN = "charts/avg_episodic_return"
AVERAGE_WINDOW = 100  # episodes, as SB3's rollout/ep_len_mean
EPISODES_CSV, LOSSES_CSV, EVALS_CSV, FRONTS_CSV = "episodes.csv", "losses.csv", "evals.csv", "fronts.csv"
EVAL_COLUMNS = ("step", "hypervolume", "expected_utility", "cardinality", "points")
# An episode row's own fields; its other columns are reward terms, objectives and diagnostics.
EPISODE_FIELDS = ("step", "episode", "end", "length", "return")


def format_value(value: Any) -> str:
    """CSV text of a value; floats round-trip exactly, so equal runs write equal files."""
    if value is None:
        return ""
    if isinstance(value, bool | str):
        return str(value)
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


class CsvLog:
    """An append-only CSV file; its header, written with the first row, fixes the columns."""

    def __init__(self, path: Path, columns: Sequence[str] | None = None) -> None:
        self.path = path
        existing = read_csv_header(path)
        self._columns = existing or (list(columns) if columns else None)
        self._file = path.open("a", newline="")
        self._writer = csv.writer(self._file)
        if self._columns and not existing:
            self._writer.writerow(self._columns)

    def append(self, row: Mapping[str, Any]) -> None:
        if self._columns is None:
            self._columns = list(row)
            self._writer.writerow(self._columns)
        unknown = set(row) - set(self._columns)
        if unknown:
            raise ValueError(f"{self.path.name}: columns {sorted(unknown)} are not in its header {self._columns}")
        self._writer.writerow([format_value(row.get(column)) for column in self._columns])

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def read_csv_header(path: Path) -> list[str] | None:
    if not path.is_file():
        return None
    with path.open(newline="") as file:
        return next(csv.reader(file), None)


def read_csv(path: Path) -> list[dict[str, str]]:
    """The complete rows of a log (a row cut short by a killed process is left out)."""
    if not path.is_file():
        return []
    with path.open(newline="") as file:
        reader = csv.reader(file)
        header = next(reader, None)
        if header is None:
            return []
        return [dict(zip(header, row, strict=True)) for row in reader if len(row) == len(header)]


@dataclass(frozen=True)
class ResumePoint:
    """Where a checkpoint left the logs: its step, and the episodes the recorder had finished."""

    step: int
    episodes: int


def truncate_csv(path: Path, keep: Callable[[dict[str, str]], bool]) -> list[dict[str, str]]:
    """Keep the rows ``keep`` accepts; return them.

    Rows up to a checkpoint are flushed before it is written, so a row cut short by a kill is
    either incomplete (dropped by :func:`read_csv`) or one of those written after the checkpoint.
    """
    header = read_csv_header(path)
    if header is None:
        return []
    rows = [row for row in read_csv(path) if keep(row)]
    temporary = path.with_suffix(".tmp")
    with temporary.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(header)
        writer.writerows([row[c] for c in header] for row in rows)
    os.replace(temporary, path)
    return rows


class RunLogger:
    """Writes one run's episodes, losses and evaluations to CSV, TensorBoard and W&B.

    Args:
        experiment: The experiment (W&B project, group, mode and config).
        arm: The run's arm.
        seed: The run's seed.
        loss_names: The loss columns (``actor_loss``, ``critic_loss``, ...).
        objective_names: Names of the vector objectives, if the run is evaluated on them.
        wandb_id: The run's W&B id, the same in every session of the run.
        resume: Where the checkpoint left the logs when resuming, else ``None``.
    """

    def __init__(
        self,
        experiment: Experiment,
        arm: ArmSpec,
        seed: int,
        loss_names: Sequence[str],
        objective_names: Sequence[str],
        wandb_id: str,
        resume: ResumePoint | None,
    ) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.run_dir = experiment.run_dir(arm, seed)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._objectives = tuple(objective_names)
        self._recent_lengths: deque[int] = deque(maxlen=AVERAGE_WINDOW)
        self._recent_returns: deque[float] = deque(maxlen=AVERAGE_WINDOW)
        history = self._truncate(resume) if resume is not None else {}
        self._episodes = CsvLog(self.run_dir / EPISODES_CSV)
        self._losses = CsvLog(self.run_dir / LOSSES_CSV, ["step", *loss_names])
        self._logs = [self._episodes, self._losses]
        if self._objectives:  # evaluated on the vector objectives
            width = len(self._objectives)
            front_columns = ["step", "point", "on_front", *(f"weight_{i}" for i in range(width))]
            front_columns += [f"objective_{i}" for i in range(width)]
            self._evals = CsvLog(self.run_dir / EVALS_CSV, EVAL_COLUMNS)
            self._fronts = CsvLog(self.run_dir / FRONTS_CSV, front_columns)
            self._logs += [self._evals, self._fronts]
        purge = None if resume is None else resume.step + 1
        self._tb = SummaryWriter(str(self.run_dir / "tb"), purge_step=purge, flush_secs=30)
        self._wandb = self._start_wandb(experiment, arm, seed, wandb_id)
        self._wandb_floor = self._wandb.step  # steps up to here are already in W&B (a resumed online run)
        self._replay(history)

    def _truncate(self, resume: ResumePoint) -> dict[str, list[dict[str, str]]]:
        history = {
            EPISODES_CSV: truncate_csv(self.run_dir / EPISODES_CSV, lambda r: int(r["episode"]) < resume.episodes)
        }
        for name in (LOSSES_CSV, EVALS_CSV, FRONTS_CSV):
            history[name] = truncate_csv(self.run_dir / name, lambda r: int(r["step"]) <= resume.step)
        return history

    def _start_wandb(self, experiment: Experiment, arm: ArmSpec, seed: int, wandb_id: str):
        import wandb

        run = wandb.init(
            project=experiment.wandb_project,
            entity=experiment.wandb_entity,
            name=experiment.run_name(arm, seed),
            group=experiment.directory.name,
            job_type=arm.name,
            id=wandb_id,
            config={**experiment.config, "arm": arm.name, "algo": arm.algo, "env_id": arm.env_id, "seed": seed},
            dir=str(self.run_dir),
            mode=experiment.wandb_mode,
            resume="allow" if experiment.wandb_mode == "online" else None,
            reinit="create_new",  # leaves wandb.run unset, so library calls cannot end this run
            settings=wandb.Settings(console="off", x_disable_stats=True, silent=True),
        )
        if experiment.wandb_mode == "offline":
            current = Path(run.dir).parent
            for folder in (self.run_dir / "wandb").glob(f"offline-run-*-{wandb_id}"):
                if folder != current:
                    shutil.rmtree(folder)  # superseded: this run replays its history
        return run

    def _replay(self, history: Mapping[str, list[dict[str, str]]]) -> None:
        """Send the kept history to W&B again (and rebuild the running averages), in step order."""
        fronts: dict[int, list[dict[str, str]]] = {}
        for row in history.get(FRONTS_CSV, []):
            fronts.setdefault(int(row["step"]), []).append(row)
        records = [(int(r["step"]), 0, i, "episode", r) for i, r in enumerate(history.get(EPISODES_CSV, []))]
        records += [(int(r["step"]), 1, i, "losses", r) for i, r in enumerate(history.get(LOSSES_CSV, []))]
        records += [(int(r["step"]), 2, i, "eval", r) for i, r in enumerate(history.get(EVALS_CSV, []))]
        for step, _, _, kind, row in sorted(records, key=lambda record: record[:3]):
            if kind == "episode":
                payload = self._episode_payload(_numbers(row))
            elif kind == "losses":
                payload = _prefixed("losses", _numbers(row))
            else:
                payload = self._eval_payload(_numbers(row), [_numbers(point) for point in fronts.get(step, [])])
            if payload:
                self._to_wandb(step, payload)

    def episode(self, row: Mapping[str, Any]) -> None:
        """One finished (or cut) episode from :class:`~harness.envs.EpisodeRecorder`."""
        self._episodes.append(row)
        payload = self._episode_payload(row)
        if payload:
            self._publish(int(row["step"]), payload)

    def _episode_payload(self, row: Mapping[str, Any]) -> dict[str, float]:
        if row["end"] == "cut":  # not an episode of the task: in the CSV only, for the step count
            return {}
        self._recent_lengths.append(int(row["length"]))
        self._recent_returns.append(float(row["return"]))
        payload = {
            EPISODE_LENGTH: float(row["length"]),
            EPISODE_RETURN: float(row["return"]),
            AVG_EPISODE_LENGTH: sum(self._recent_lengths) / len(self._recent_lengths),
            AVG_EPISODE_RETURN: sum(self._recent_returns) / len(self._recent_returns),
        }
        for key, value in row.items():
            if key.startswith("reward_"):
                payload[f"rewards/{key[len('reward_') :]}"] = float(value)
            elif key.startswith("objective_"):
                payload[f"objectives/{self._objective_name(int(key.split('_')[1]))}"] = float(value)
            elif key not in EPISODE_FIELDS and value not in ("", None):
                payload[f"diagnostics/{key}"] = float(value)
        return payload

    def losses(self, step: int, values: Mapping[str, float]) -> None:
        """Losses as the algorithm reported them at ``step``."""
        self._losses.append({"step": step, **values})
        self._publish(step, _prefixed("losses", values))

    def evaluation(self, step: int, result: Any) -> None:
        """A vector-objective evaluation (:class:`~harness.pareto.FrontResult`) at ``step``."""
        summary = {
            "step": step,
            "hypervolume": result.hypervolume,
            "expected_utility": result.expected_utility,
            "cardinality": result.cardinality,
            "points": len(result.points),
        }
        self._evals.append(summary)
        points = []
        for index, point in enumerate(result.points):
            row = {"step": step, "point": index, "on_front": int(point.on_front)}
            if point.weights is not None:
                row.update({f"weight_{i}": w for i, w in enumerate(point.weights)})
            row.update({f"objective_{i}": v for i, v in enumerate(point.values)})
            self._fronts.append(row)
            points.append(row)
        self._publish(step, self._eval_payload(summary, points))

    def _eval_payload(self, summary: Mapping[str, Any], points: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        payload: dict[str, Any] = {
            f"eval/{key}": float(summary[key]) for key in ("hypervolume", "expected_utility", "cardinality")
        }
        if len(points) == 1:  # a single-objective arm: its point, objective by objective
            for i, name in enumerate(self._objectives):
                payload[f"eval/{name}"] = float(points[0][f"objective_{i}"])
        payload["eval/front"] = [
            [float(p[f"objective_{i}"]) for i in range(len(self._objectives))] for p in points if int(p["on_front"])
        ]
        return payload

    def speed(self, step: int, steps_per_second: float) -> None:
        """Training speed (charts/SPS, as CleanRL); not in the CSV files, which stay deterministic."""
        self._publish(step, {"charts/SPS": steps_per_second})

    def _objective_name(self, index: int) -> str:
        return self._objectives[index] if index < len(self._objectives) else f"objective_{index}"

    def _publish(self, step: int, payload: Mapping[str, Any]) -> None:
        for key, value in payload.items():
            if key != "eval/front":
                self._tb.add_scalar(key, value, step)
        self._to_wandb(step, payload)

    def _to_wandb(self, step: int, payload: Mapping[str, Any]) -> None:
        if step <= self._wandb_floor:
            return
        import wandb

        data = dict(payload)
        if "eval/front" in data:
            data["eval/front"] = wandb.Table(columns=list(self._objectives), data=data["eval/front"])
        self._wandb.log({**data, "global_step": step}, step=step)

    def flush(self) -> None:
        for log in self._logs:
            log.flush()
        self._tb.flush()

    def close(self) -> None:
        self.flush()
        for log in self._logs:
            log.close()
        self._tb.close()
        self._wandb.finish()


def _prefixed(group: str, values: Mapping[str, Any]) -> dict[str, float]:
    return {
        f"{group}/{key}": float(value) for key, value in values.items() if key != "step" and value not in ("", None)
    }


def _numbers(row: Mapping[str, str]) -> dict[str, Any]:
    """A CSV row with its numbers parsed (text columns, and empty cells, as they are)."""
    parsed: dict[str, Any] = {}
    for key, value in row.items():
        try:
            parsed[key] = float(value) if value else value
        except ValueError:
            parsed[key] = value
    return parsed


def rows_of(path: Path) -> Iterable[dict[str, Any]]:
    """The rows of a log with numbers parsed."""
    return (_numbers(row) for row in read_csv(path))
