"""Mutants of the batched envs (``pz_faultyrobots/ant/batched.py``, ``pz_faultyrobots/batched.py``)
and their faces (``BatchedVecEnv`` in ``wrappers/sb3.py``, ``FaultyAntVectorEnv`` in
``faulty_ant_gym.py``), each against the side-by-side tests with single envs."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

A = "pz_faultyrobots/ant/batched.py"
B = "pz_faultyrobots/batched.py"
S = "pz_faultyrobots/wrappers/sb3.py"
G = "pz_faultyrobots/faulty_ant_gym.py"
T = ("tests/test_batched.py",)

MUTATIONS = [
    Mutant("velocity-before-after", "batched_ant", A,
           "velocity = (self._xy - before) / self.dt", "velocity = (before - self._xy) / self.dt", T),
    Mutant("clip-low-only", "batched_ant", A,
           "np.minimum(clipped, self._force_range[1], out=clipped)", "pass", T),
    Mutant("health-strict-low", "batched_ant", A,
           "healthy = finite & (low <= z) & (z <= high)", "healthy = finite & (low < z) & (z <= high)", T),
    Mutant("ctrl-cost-on-command", "batched_ant", A,
           "ctrl_cost = ctrl_weight * np.square(applied).sum(axis=1)",
           "ctrl_cost = ctrl_weight * np.square(command).sum(axis=1)", T),
    Mutant("contact-cost-skips-world", "batched_ant", A,
           "contact_cost = contact_weight * np.square(clipped).reshape(n, -1).sum(axis=1)",
           "contact_cost = contact_weight * np.square(clipped[:, 1:]).reshape(n, -1).sum(axis=1)", T),
    Mutant("reward-association", "batched_ant", A,
           "reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)",
           "reward = forward_reward + healthy_reward - ctrl_cost - contact_cost", T),
    Mutant("step-count-after-observe", "batched_ant", A,
           "        self._t += 1\n        t = self._t\n", "        t = self._t + 1\n", T),
    Mutant("truncate-one-late", "batched_ant", A,
           "truncated = t >= self._max_cycles", "truncated = t > self._max_cycles", T),
    Mutant("terminate-ignores-flag", "batched_ant", A,
           "terminated = unstable | (~healthy & self._terminate)", "terminated = unstable | ~healthy", T),
    Mutant("no-new-warning-check", "batched_ant", A,
           "unstable = new_warning | ~calm | ~finite | ~np.isfinite(reward)",
           "unstable = ~calm | ~finite | ~np.isfinite(reward)", T),
    Mutant("unstable-reward-kept", "batched_ant", A, "            reward[unstable] = 0.0\n", "", T),
    Mutant("faults-skip-controls", "batched_ant", A,
           "applied[c] = envs[c].injector.apply_controls(command[c], int(t[c]))", "pass", T),
    Mutant("faults-controls-next-step", "batched_ant", A,
           "applied[c] = envs[c].injector.apply_controls(command[c], int(t[c]))",
           "applied[c] = envs[c].injector.apply_controls(command[c], int(t[c]) + 1)", T),
    Mutant("delay-history-skipped", "batched_ant", A,
           "if inj._actuator_drawn or inj._history.shape[0] > 1]", "if inj._actuator_drawn]", T),
    Mutant("sensor-faults-skipped", "batched_ant", A,
           "source[c, :self._n_readings] = injector.apply_readings(state[c], tc)", "pass", T),
    Mutant("health-not-observed", "batched_ant", A,
           "source[c, self._health_col:self._zero_col] = health", "pass", T),
    Mutant("reset-keeps-applied", "batched_ant", A, "        self._applied[c] = 0.0\n", "", T),
    Mutant("final-obs-after-reset", "batched_ant", A,
           "infos[\"final_obs\"] = observations.copy()", "infos[\"final_obs\"] = observations", T),
    Mutant("no-reset-of-ended", "batched_ant", A,
           "            for c in ended.tolist():\n                self._reset_copy(c, None)\n",
           "            pass\n", T),
    Mutant("stale-seen-after-reset", "batched_ant", A, "        self._seen[c] = physics.blew_up._seen\n", "", T),
    Mutant("sync-misses-last-ctrl", "batched_ant", A,
           "            env.injector._last_ctrl[:] = self._applied[c]", "            pass", T),
    Mutant("command-order", "batched_ant", A,
           "command_take[first._act_index] = flat_of_joint", "command_take[:] = flat_of_joint", T),
    Mutant("seed-offset", "batched", B, "return [int(seed) + c for c in range(n)]",
           "return [int(seed) for c in range(n)]", T),
    Mutant("set-faults-first-copy-only", "batched", B,
           "        for c in chosen:\n            self._sync(c)\n            self.envs[c].set_faults(schedule)",
           "        for c in chosen[:1]:\n            self._sync(c)\n            self.envs[c].set_faults(schedule)", T),
    Mutant("vec-truncated-flag", "batched_faces", S,
           "info[\"TimeLimit.truncated\"] = bool(truncations[c, i] and not terminations[c, i])",
           "info[\"TimeLimit.truncated\"] = bool(truncations[c, i])", T),
    Mutant("vec-terminal-obs-new", "batched_faces", S,
           "info[\"terminal_observation\"] = final_obs[c, i].copy()",
           "info[\"terminal_observation\"] = self._slots(observations).reshape(self.n_copies, n, -1)[c, i]", T),
    Mutant("vec-seed-per-slot", "batched_faces", S,
           "seeds = [self._seeds[c * n] for c in range(self.n_copies)]",
           "seeds = [self._seeds[c] for c in range(self.n_copies)]", T),
    Mutant("vec-state-final", "batched_faces", S,
           "                        info[\"state\"] = states[c]\n                slot_infos[c] = row",
           "                        info[\"state\"] = final_states[c]\n                slot_infos[c] = row", T),
    Mutant("gym-final-info-unmasked", "batched_faces", G,
           "out[\"final_info\"] = self._infos(infos[\"final_info\"], final)",
           "out[\"final_info\"] = self._infos(infos[\"final_info\"])", T),
]
