"""Reward terms shared by the package's environments and wrappers."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bh_dyn_env._checks import is_finite_number

EFFICIENCY_FORMS = ("bounded", "paper")


def objective_vector(info: dict) -> np.ndarray:
    """The float32 vector reward [forward, robustness, efficiency] from the reward_* terms of info.

    The survive reward and the control cost belong to no single objective; a third of their
    sum is added to each, which makes the scalar env's reward the linear scalarization with
    unit weights.
    """
    vector = np.array([info["reward_forward"], info["reward_robustness"], info["reward_efficiency"]], dtype=np.float32)
    vector += np.float32((info["reward_survive"] + info["reward_ctrl"]) / 3)
    return vector


def mechanical_power(qfrc_actuator: np.ndarray, qvel: np.ndarray) -> float:
    """Total absolute actuator power ``sum_i |tau_i qdot_i|`` (W), from MjData's fields of those names.

    ``qfrc_actuator`` is zero on unactuated dofs (the free joint), so all dofs are summed.
    """
    return float(abs(qfrc_actuator).dot(abs(qvel)))


@dataclass(frozen=True, slots=True)
class EfficiencyReward:
    """The efficiency term of Eq. 6 over one control step.

    ``"bounded"``: ``weight * M g d / (M g d + E + epsilon)``, with ``d`` the planar CoM
    displacement and ``E = power * dt``, i.e. ``weight / (1 + cost of transport)``, in
    ``[0, weight)``. ``"paper"``: the paper's ``weight * (dx^2 + dy^2) / sum|tau qdot|``, made
    finite by adding ``epsilon`` to the power.

    Attributes:
        form: ``"bounded"`` or ``"paper"``.
        weight: ``K_e``.
        dt: Control period (s).
        robot_weight: ``M g`` (N).
        epsilon: Regulariser (J for ``"bounded"``, W for ``"paper"``).
    """

    form: str
    weight: float
    dt: float
    robot_weight: float
    epsilon: float

    def __post_init__(self) -> None:
        if self.form not in EFFICIENCY_FORMS:
            raise ValueError(f"efficiency_form must be one of {EFFICIENCY_FORMS}, got {self.form!r}")
        if not (is_finite_number(self.epsilon) and self.epsilon > 0):
            raise ValueError(f"efficiency_epsilon must be a positive number, got {self.epsilon!r}")

    def __call__(self, dx: float, dy: float, power: float) -> float:
        planar = dx * dx + dy * dy
        if self.form == "bounded":
            transport = self.robot_weight * math.sqrt(planar)
            return self.weight * transport / (transport + power * self.dt + self.epsilon)
        return self.weight * planar / (power + self.epsilon)
