"""Independent learners' threads take turns: a fixed order of compute, and a failure stops all."""

import threading

import numpy as np
import pytest

from baselines.common.independent import Lockstep, learn_side_by_side


class _Venv:
    n_agents, n_copies = 3, 1

    def __init__(self):
        self.steps = 0

    def reset(self):
        return np.zeros((3, 1))

    def step(self, joint):
        self.steps += 1
        return joint, None, None, None


class _Model:
    """Logs its turns: between two meetings it 'computes' (appends its index, with a pause that
    would let another thread in if the turns were not enforced)."""

    def __init__(self, lockstep, agent, log, fail_at=None):
        self.lockstep, self.agent, self.log, self.fail_at = lockstep, agent, log, fail_at

    def learn(self, total_timesteps, callback=None, reset_num_timesteps=True):
        self.lockstep.meet("reset", self.agent)
        for t in range(total_timesteps):
            self.log.append(self.agent)
            threading.Event().wait(0.001)
            if t == self.fail_at:
                raise ValueError("model failed")
            joint = self.lockstep.meet("step", self.agent, np.full((1, 1), 10 * t + self.agent))[0]
            assert joint.ravel().tolist() == [10 * t, 10 * t + 1, 10 * t + 2]  # every agent's action of step t


def test_threads_compute_in_turn_and_meet_at_every_step():
    venv = _Venv()
    lockstep, log = Lockstep(venv), []
    models = [_Model(lockstep, i, log) for i in range(3)]
    learn_side_by_side(models, lockstep, 20, [None] * 3, reset_num_timesteps=True)
    assert log == [0, 1, 2] * 20 and venv.steps == 20


def test_a_failing_thread_stops_the_others_with_its_own_error():
    lockstep, log = Lockstep(_Venv()), []
    models = [_Model(lockstep, i, log, fail_at=5 if i == 1 else None) for i in range(3)]
    with pytest.raises(ValueError, match="model failed"):
        learn_side_by_side(models, lockstep, 20, [None] * 3, reset_num_timesteps=True)
    assert log == [0, 1, 2] * 5 + [0, 1]
