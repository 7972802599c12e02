"""Telling a numerical blow-up from physics: what both envs treat as ``physics_unstable``.

MuJoCo resets the state by itself when positions, velocities or accelerations diverge (beyond
``1e10``, or NaN) and counts a warning; a state can also stay finite and still be nonsense (a
body moved by ``1e9`` m, a velocity of ``1e9`` m/s), and rewards computed from it are then huge
and finite. :class:`BlowUpDetector` flags a step after which any of these holds:

* one of MuJoCo's divergence warnings (``mjWARN_BADQPOS``, ``mjWARN_BADQVEL``,
  ``mjWARN_BADQACC``) was counted during the step;
* ``qpos`` or ``qvel`` holds a non-finite value;
* the velocity vector (all degrees of freedom, m/s and rad/s) is longer than :data:`MAX_SPEED`
  (over 20 000 steps of bang-bang random actions it reached 36 for the ant and 24 for soccer
  twos), or a speed the env measures itself (the ant's torso speed from its displacement)
  exceeds it;
* the watched positions (``qpos`` entries given at construction), as one vector, are farther
  than ``max_position`` from the origin.

Each check is a dot product or a comparison (a few microseconds a step): NaN fails every
comparison, and a huge value's square overflows to infinity, which fails them too.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

#: Largest plausible length of the velocity vector (m/s and rad/s together).
MAX_SPEED = 1000.0

_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                   mujoco.mjtWarning.mjWARN_BADQACC))


class BlowUpDetector:
    """Checks a simulation after each env step; :meth:`reset` after every (re)initialisation."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, max_speed: float = MAX_SPEED,
                 positions: np.ndarray | None = None, max_position: float | None = None):
        self.model, self.data = model, data
        self.max_speed = float(max_speed)
        self._speed_sq = self.max_speed**2
        self.positions = None if positions is None else np.asarray(positions, dtype=np.intp)
        self.max_position = max_position
        self._position_sq = None if max_position is None else float(max_position) ** 2
        self._numbers = data.warning.number  # live views: MjData's arrays never move
        self._qpos, self._qvel = data.qpos, data.qvel
        self._seen = 0

    def warnings(self) -> int:
        """How many divergence warnings MuJoCo has counted since ``data`` was last reset."""
        numbers = self._numbers
        return int(numbers[_WARNINGS[0]] + numbers[_WARNINGS[1]] + numbers[_WARNINGS[2]])

    def reset(self) -> None:
        """Take the current warning count as the baseline (call after any reset of ``data``)."""
        self._seen = self.warnings()

    def __call__(self, *speeds: float) -> bool:
        """Whether the step just taken blew up (see the module docstring); ``speeds`` are extra
        speeds the env measured itself."""
        warnings = self.warnings()
        new_warning = warnings != self._seen
        self._seen = warnings
        if new_warning:
            return True
        qvel, qpos = self._qvel, self._qpos
        if not (qvel.dot(qvel) <= self._speed_sq and qpos.dot(qpos) < math.inf):
            return True
        limit = self.max_speed
        for speed in speeds:
            if not -limit <= speed <= limit:
                return True
        if self.positions is not None:
            watched = qpos[self.positions]
            if not watched.dot(watched) <= self._position_sq:
                return True
        return False
