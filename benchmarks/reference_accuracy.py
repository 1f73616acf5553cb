"""Accuracy of every registered environment's LIPM reference, replayed kinematically on its model.

For each environment: the largest distance of a sole from its target and of the whole-body CoM
from its target when base and joints are set from the reference, and the smallest margin of a
tracked joint from its limits.

    python benchmarks/reference_accuracy.py
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import bh_dyn_env
from bh_dyn_env.reference import generate_reference, replay_errors


def accuracy(env_id: str) -> dict[str, float]:
    """Replay errors (m) and joint-limit margin (deg) of ``env_id``'s freshly generated reference."""
    base = gym.make(env_id, disable_env_checker=True).unwrapped
    model, spec = base.model, base.biped_spec
    reference = generate_reference(model, spec, base.gait, base.dt, use_cache=False)
    sole, com = replay_errors(model, spec, reference)
    joints = [model.joint(name) for name in spec.leg_joints]
    angles = reference.qpos[:, [joint.qposadr[0] for joint in joints]]
    low, high = np.array([joint.range for joint in joints]).reshape(-1, 2).T
    margin = float(np.degrees(min((angles - low).min(), (high - angles).min())))
    return {"samples": len(reference), "sole_error": sole, "com_error": com, "limit_margin_deg": margin}


def main() -> dict[str, dict[str, float]]:
    results = {}
    for env_id in bh_dyn_env.ENV_IDS:
        results[env_id] = r = accuracy(env_id)
        errors = f"max sole error {r['sole_error']:.2e} m, max CoM error {r['com_error']:.2e} m"
        margin = f"smallest joint-limit margin {r['limit_margin_deg']:.2f} deg"
        print(f"{env_id:20s} {r['samples']:4d} samples: {errors}, {margin}")
    return results


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()  # no options; --help says what it does
    main()
