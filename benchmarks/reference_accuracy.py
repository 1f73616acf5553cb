"""Accuracy of every registered environment's LIPM reference on its model, and the torque it needs.

For each environment: the largest distance of a foot frame from its target and of the whole-body CoM
from its target when base and joints are set from the reference, and the smallest margin of a
tracked joint from its limits. Then, by inverse dynamics, the torque each joint of the stance leg
needs to follow the reference in single support, against its actuator's peak: the reference is
planned kinematically, and nothing keeps it within the actuators' torques.

    python benchmarks/reference_accuracy.py
"""

from __future__ import annotations

import argparse
import copy
import statistics

import gymnasium as gym
import mujoco
import numpy as np

import bh_dyn_env
from bh_dyn_env.reference import ReferenceTrajectory, generate_reference, replay_errors
from bh_dyn_env.reference.ik import FootFrame


def accuracy(base: gym.Env, reference: ReferenceTrajectory) -> dict[str, float]:
    """Replay errors (m) and joint-limit margin (deg) of ``reference`` on the unwrapped env ``base``'s model."""
    model, spec = base.model, base.biped_spec
    foot, com = replay_errors(model, spec, reference)
    joints = [model.joint(name) for name in spec.leg_joints]
    angles = reference.qpos[:, [joint.qposadr[0] for joint in joints]]
    low, high = np.array([joint.range for joint in joints]).reshape(-1, 2).T
    margin = float(np.degrees(min((angles - low).min(), (high - angles).min())))
    return {"samples": len(reference), "foot_error": foot, "com_error": com, "limit_margin_deg": margin}


def single_support_torque(base: gym.Env, reference: ReferenceTrajectory) -> dict[str, dict[str, float]]:
    """Per tracked joint of the stance leg, the torque the reference needs in single support over the
    actuator's peak (gear times the largest control): the median over the samples and the share of
    them above 1.

    Inverse dynamics of the reference's postures, with velocities and accelerations from its finite
    differences and contacts left out (:func:`stance_forces`).
    """
    model = copy.deepcopy(base.model)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    data, spec = mujoco.MjData(model), base.biped_spec
    qvel, qacc = reference_rates(model, reference)
    tracked = set(getattr(base, "tracked_joints", spec.leg_joints))
    actuators = [i for i in range(model.nu) if model.joint(model.actuator_trnid[i, 0]).name in tracked]
    dofs = model.jnt_dofadr[model.actuator_trnid[actuators, 0]]
    peak = model.actuator_gear[actuators, 0] * np.abs(model.actuator_ctrlrange[actuators]).max(axis=1)
    feet = [FootFrame(model, name) for name in spec.feet]
    ratios: dict[str, list[float]] = {}
    for k in np.flatnonzero(reference.stance.sum(axis=1) == 1)[1:-1]:  # inner samples: central differences
        data.qpos[:], data.qvel[:], data.qacc[:] = reference.qpos[k], qvel[k], qacc[k]
        stance = int(np.argmax(reference.stance[k]))  # the foot that bears the weight: right, left
        side = ("right", "left")[stance]
        torque, _ = stance_forces(model, data, feet[stance], spec.root_body)
        for i, ratio in zip(actuators, np.abs(torque[dofs]) / peak, strict=True):
            name = model.actuator(i).name
            if name.startswith(side):
                ratios.setdefault(name.removeprefix(side).strip("_"), []).append(float(ratio))
    return {joint: {"median": statistics.median(r), "above_peak": float(np.mean(np.array(r) > 1))}
            for joint, r in ratios.items()}  # fmt: skip


def reference_rates(model: mujoco.MjModel, reference: ReferenceTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (backward differences) and accelerations (their central differences) of the reference."""
    qvel = np.zeros((len(reference), model.nv))
    for k in range(1, len(reference)):
        mujoco.mj_differentiatePos(model, qvel[k], reference.dt, reference.qpos[k - 1], reference.qpos[k])
    return qvel, np.gradient(qvel, reference.dt, axis=0)


def stance_forces(
    model: mujoco.MjModel, data: mujoco.MjData, foot: FootFrame, root_body: str
) -> tuple[np.ndarray, np.ndarray]:
    """The joint forces (an ``nv`` vector, zero on the root) and the wrench on ``foot`` (force, then moment)
    that give ``data``'s state its ``qacc``, ``model`` having its contacts disabled.

    The six root dofs are driven by the foot's wrench alone, which fixes it, and with it every joint force.
    """
    mujoco.mj_inverse(model, data)
    jacobian = np.zeros((6, model.nv))
    foot.jacobian(model, data, jacobian[:3], jacobian[3:])
    dof = model.body_dofadr[model.body(root_body).id]
    root = slice(dof, dof + 6)
    wrench = np.linalg.solve(jacobian[:, root].T, data.qfrc_inverse[root])
    return data.qfrc_inverse - jacobian.T @ wrench, wrench


def main() -> dict[str, dict[str, float]]:
    results, torques = {}, {}
    for env_id in bh_dyn_env.ENV_IDS:
        base = gym.make(env_id, disable_env_checker=True).unwrapped
        reference = generate_reference(base.model, base.biped_spec, base.gait, base.dt, use_cache=False)  # solved anew
        results[env_id] = r = accuracy(base, reference)
        torques[env_id] = single_support_torque(base, reference)
        errors = f"max foot error {r['foot_error']:.2e} m, max CoM error {r['com_error']:.2e} m"
        margin = f"smallest joint-limit margin {r['limit_margin_deg']:.2f} deg"
        print(f"{env_id:20s} {r['samples']:4d} samples: {errors}, {margin}")
    print("\nTorque the reference needs in single support over the actuator's peak, stance leg: median (share of")
    print("samples above the peak)")
    for env_id, torque in torques.items():
        results[env_id]["torque"] = torque
        cells = ", ".join(f"{joint} {t['median']:.2f} ({t['above_peak']:.0%})" for joint, t in torque.items())
        print(f"{env_id:20s} {cells}")
    return results


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()  # no options; --help says what it does
    main()
