"""Reliability of the SB3 adapter's worker processes (issue 10, finding 5) and the docs' snippet
that starts them.

Each test is one finding of the reliability probe and failed before its fix.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv, WorkerError  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make_ant():
    return pz_faultyrobots.make("faulty_ant-v0", partition="2x4", max_cycles=30)


def broken_env():
    raise ValueError("this factory cannot build an env")


def zeros(venv):
    return np.zeros((venv.num_envs, *venv.action_space.shape))


def test_a_killed_worker_is_named_and_close_reaps_the_others():
    venv = PettingZooVecEnv([make_ant] * 3, processes=True, timeout=30)
    venv.reset()
    venv.step(zeros(venv))
    victim = venv.workers[1]
    os.kill(victim.pid, signal.SIGKILL)
    victim.join(5)
    with pytest.raises(WorkerError, match=rf"worker of copy 1 \(pid {victim.pid}\) was killed by signal SIGKILL"):
        venv.step(zeros(venv))
    with pytest.raises(WorkerError, match="unusable.*copy 1"):
        venv.reset()
    venv.close()
    venv.close()  # idempotent
    assert not any(w.is_alive() for w in venv.workers)


def test_an_exception_in_a_worker_arrives_with_its_type_and_text_and_the_worker_goes_on():
    venv = PettingZooVecEnv([make_ant] * 2, processes=True, timeout=30)
    try:
        venv.reset()
        with pytest.raises(ValueError, match=r"in the env worker of copy \d \(pid \d+\): Unknown fault target 'leg_9'"):
            venv.env_method("set_faults", ["dead(leg_9)"])
        venv.step(zeros(venv))  # every answer was read: the next step gets its own results
        assert venv.get_attr("step_count") == [1] * venv.num_envs
    finally:
        venv.close()


def test_a_worker_that_cannot_build_its_env_fails_the_construction_and_leaves_no_worker():
    before = {p.pid for p in __import__("multiprocessing").active_children()}
    with pytest.raises(ValueError, match=r"in the env worker of copy 1 .*: this factory cannot build an env"):
        PettingZooVecEnv([make_ant, broken_env], processes=True)
    time.sleep(0.5)
    assert {p.pid for p in __import__("multiprocessing").active_children()} <= before


def test_a_stopped_worker_times_out_instead_of_hanging():
    venv = PettingZooVecEnv([make_ant] * 2, processes=True, timeout=1.5)
    venv.reset()
    os.kill(venv.workers[0].pid, signal.SIGSTOP)
    start = time.perf_counter()
    try:
        with pytest.raises(WorkerError, match=r"copy 0 .* sent no answer in 1.5 s"):
            venv.step(zeros(venv))
        assert time.perf_counter() - start < 10
    finally:
        venv.close()
    assert not any(w.is_alive() for w in venv.workers)


def test_fork_is_refused_with_the_valid_start_methods():
    with pytest.raises(ValueError, match="start_method 'fork' is not supported; valid: forkserver, spawn"):
        PettingZooVecEnv([make_ant] * 2, processes=True, start_method="fork")


@pytest.mark.parametrize("processes", [False, True])
def test_a_closed_vecenv_refuses_to_step(processes):
    venv = PettingZooVecEnv([make_ant] * 2, processes=processes)
    venv.reset()
    venv.close()
    for call in (venv.reset, lambda: venv.step(zeros(venv)), lambda: venv.env_method("step_count")):
        with pytest.raises(RuntimeError, match="closed"):
            call()


def test_the_readme_snippet_runs_as_a_script(tmp_path):
    readme = open(os.path.join(ROOT, "docs", "sb3.md")).read()
    section = readme.split("# Training with Stable-Baselines3")[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert 'if __name__ == "__main__":' in code and "processes=True" in code
    code = code.replace("100_000", "64").replace('PPO("MlpPolicy", venv)', 'PPO("MlpPolicy", venv, n_steps=2, batch_size=64)')
    script = tmp_path / "train.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": ROOT})
    assert done.returncode == 0, done.stderr[-3000:]
