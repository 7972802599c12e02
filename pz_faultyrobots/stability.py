"""Telling a numerical blow-up from physics: what both envs treat as ``physics_unstable``.

MuJoCo resets the state by itself when positions, velocities or accelerations diverge (beyond
``1e10``, or NaN) and counts a warning; a state can also stay finite and still be nonsense (a
body moved by ``1e9`` m, a velocity of ``1e9`` m/s), and rewards computed from it are then huge
and finite. :class:`BlowUpDetector` flags a step after which any of these holds:

* one of MuJoCo's divergence warnings (``mjWARN_BADQPOS``, ``mjWARN_BADQVEL``,
  ``mjWARN_BADQACC``) was counted during the step;
* ``qpos`` or ``qvel`` holds a non-finite value;
* a velocity entry exceeds :data:`MAX_SPEED` in magnitude (m/s or rad/s: far beyond what the
  envs' actuators reach, some hundred times their fastest motion), or a speed the env measures
  itself (the ant's torso speed from its displacement) does;
* a watched position (``qpos`` entries given at construction) lies farther than
  ``max_position`` from the origin.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: Largest plausible |velocity| of any degree of freedom, in m/s or rad/s.
MAX_SPEED = 1000.0

_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                   mujoco.mjtWarning.mjWARN_BADQACC))


class BlowUpDetector:
    """Checks a simulation after each env step; :meth:`reset` after every (re)initialisation."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, max_speed: float = MAX_SPEED,
                 positions: np.ndarray | None = None, max_position: float | None = None):
        self.model, self.data = model, data
        self.max_speed = float(max_speed)
        self.positions = None if positions is None else np.asarray(positions, dtype=np.intp)
        self.max_position = max_position
        self._seen = 0

    def warnings(self) -> int:
        """How many divergence warnings MuJoCo has counted since ``data`` was last reset."""
        warning = self.data.warning
        return sum(warning[w].number for w in _WARNINGS)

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
        data, limit = self.data, self.max_speed
        qvel = data.qvel
        # NaN fails every comparison, so "not (a <= b)" also catches non-finite values.
        if not (-limit <= qvel.min() and qvel.max() <= limit and np.isfinite(data.qpos).all()):
            return True
        if any(not (-limit <= s <= limit) for s in speeds):
            return True
        if self.positions is not None:
            watched = data.qpos[self.positions]
            if not (-self.max_position <= watched.min() and watched.max() <= self.max_position):
                return True
        return False
