"""A scripted, non-learning walking policy for the faulty ant: a decentralized PD-tracked gait.

Each agent drives only its own joints, towards a sinusoidal target angle per joint (a central
pattern generator with one phase per leg), with a PD law on the angle and angular velocity it
reads from **its own observation**, so sensor faults reach it as they would reach a learned
policy. All hips also turn by ``yaw_gain`` × the torso's heading (read from the torso
orientation every agent observes), which steers the body back towards +x. The parameters were
found by a random search followed by hill climbing, maximising the worst of three seeds' forward
distance minus half the sideways drift over 400 steps on ``4x2`` with ``PAPER_R2``: it walks
about 0.9 m/s forward, and a dead leg stops it. It is a baseline for demos and tests of the
fault model, not a strong controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class GaitParameters:
    """The gait's parameters: one oscillation shared by all legs, shifted by a phase per leg."""

    frequency: float = 1.6248  # Hz
    hip_amplitude: float = 0.4174  # rad
    ankle_amplitude: float = 0.3366  # rad, around the ankle's mid-range (50 degrees)
    ankle_lag: float = 3.4808  # rad, phase of the ankle behind its hip
    leg_phases: tuple[float, float, float, float] = (3.8792, 3.5826, 6.0708, 1.1848)  # legs 1..4
    kp: float = 2.8343  # control per rad of angle error
    kd: float = 0.1  # control per rad/s of angular velocity
    yaw_gain: float = 0.1691  # hip offset per rad of torso heading (clipped to +-0.3 rad)


class TrotGait:
    """Callable policy: ``actions = gait(observations)`` for the current step of ``env``."""

    def __init__(self, env, params: GaitParameters = GaitParameters()):
        base = env.unwrapped
        self.env = base
        self.params = params
        layout = base.layout
        self._slots = {}
        for agent, joints in base.agent_actuators.items():
            index = list(base.agent_obs_index[agent])
            entries = []
            for joint in joints:
                try:
                    entries.append((index.index(layout.qpos_obs[joint]), index.index(layout.qvel_obs[joint])))
                except ValueError:
                    raise ValueError(
                        f"TrotGait reads each agent's own joint angles and velocities; {agent} does "
                        "not observe them (local_categories must keep qpos and qvel at depth 0)"
                    ) from None
            leg = np.array([int(j[-1]) - 1 for j in joints])
            ankle = np.array([j.startswith("ankle") for j in joints])
            # Ankles of legs 1 and 4 bend over +30..+70 degrees, of legs 2 and 3 over -70..-30.
            sign = np.where(np.isin(leg, (0, 3)), 1.0, -1.0)
            try:  # the torso quaternion (w, x, y, z) is part of every agent's global readings
                quaternion = [index.index(layout.root_qpos_obs[k]) for k in range(1, 5)]
            except ValueError:
                raise ValueError(
                    f"TrotGait steers with the torso orientation; {agent} does not observe it "
                    "(global_categories must keep qpos)"
                ) from None
            self._slots[agent] = (np.array(entries), leg, ankle, sign, np.array(quaternion))

    def targets(self, t: int, yaw: float, leg: np.ndarray, ankle: np.ndarray, sign: np.ndarray) -> np.ndarray:
        """Target joint angles at step ``t`` and torso heading ``yaw`` for the given joints."""
        p = self.params
        phase = 2 * np.pi * p.frequency * t * self.env.dt + np.asarray(p.leg_phases)[leg]
        hip_target = p.hip_amplitude * np.sin(phase) + np.clip(p.yaw_gain * yaw, -0.3, 0.3)
        ankle_target = sign * (np.deg2rad(50.0) + p.ankle_amplitude * np.sin(phase + p.ankle_lag))
        return np.where(ankle, ankle_target, hip_target)

    def __call__(self, observations: dict) -> dict:
        t = self.env.step_count
        actions = {}
        for agent, (entries, leg, ankle, sign, quaternion) in self._slots.items():
            obs = observations[agent]
            w, x, y, z = obs[quaternion]
            yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            angle, velocity = obs[entries[:, 0]], obs[entries[:, 1]]
            error = self.targets(t, yaw, leg, ankle, sign) - angle
            actions[agent] = np.clip(self.params.kp * error - self.params.kd * velocity, -1.0, 1.0)
        return actions
