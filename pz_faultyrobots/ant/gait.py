"""A scripted, non-learning walking policy for the faulty ant: a decentralized PD-tracked gait.

Each agent drives only its own joints, towards a sinusoidal target angle per joint (a central
pattern generator with one phase per leg), with a PD law on the angle and angular velocity it
reads from **its own observation**, so sensor faults reach it as they would reach a learned
policy. The parameters were found by a short random search (then hill climbing) for forward
speed minus sideways drift on ``4x2`` with ``PAPER_R2``; it walks at about 0.6 m/s. It is a
baseline for demos and tests of the fault model, not a strong controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class GaitParameters:
    """The gait's parameters: one oscillation shared by all legs, shifted by a phase per leg."""

    frequency: float = 2.805  # Hz
    hip_amplitude: float = 0.1445  # rad
    ankle_amplitude: float = 0.2132  # rad, around the ankle's mid-range (50 degrees)
    ankle_lag: float = 5.935  # rad, phase of the ankle behind its hip
    leg_phases: tuple[float, float, float, float] = (0.1086, 5.6174, 1.1786, 3.3981)  # legs 1..4
    kp: float = 7.69  # control per rad of angle error
    kd: float = 0.1  # control per rad/s of angular velocity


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
            self._slots[agent] = (np.array(entries), leg, ankle, sign)

    def targets(self, t: int, leg: np.ndarray, ankle: np.ndarray, sign: np.ndarray) -> np.ndarray:
        """Target joint angles at step ``t`` for the joints described by the arrays."""
        p = self.params
        phase = 2 * np.pi * p.frequency * t * self.env.dt + np.asarray(p.leg_phases)[leg]
        hip_target = p.hip_amplitude * np.sin(phase)
        ankle_target = sign * (np.deg2rad(50.0) + p.ankle_amplitude * np.sin(phase + p.ankle_lag))
        return np.where(ankle, ankle_target, hip_target)

    def __call__(self, observations: dict) -> dict:
        t = self.env.step_count
        actions = {}
        for agent, (entries, leg, ankle, sign) in self._slots.items():
            obs = observations[agent]
            angle, velocity = obs[entries[:, 0]], obs[entries[:, 1]]
            error = self.targets(t, leg, ankle, sign) - angle
            actions[agent] = np.clip(self.params.kp * error - self.params.kd * velocity, -1.0, 1.0)
        return actions
