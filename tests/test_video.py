"""Frames a viewer can read (issue 35): the parts a fault acts on coloured, captions with the
step, return, score, clock and faults, soccer's players named and a camera following the ball."""

import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots.env_common import FaultyParallelEnv

pytest.importorskip("PIL")
from baselines.common.video import annotate, caption  # noqa: E402


def frames(env_id, faults, steps=3, **kwargs):
    env = pz_faultyrobots.make(env_id, render_mode="rgb_array", width=160, height=120, faults=faults, **kwargs)
    env.reset(seed=0)
    for _ in range(steps):
        env.step({a: np.zeros(env.action_space(a).shape, dtype=env.action_space(a).dtype) for a in env.agents})
    return env, env.render()


def test_the_faulty_leg_is_red_and_only_while_its_fault_acts():
    _, healthy = frames("faulty_ant-v0", None)
    _, dead = frames("faulty_ant-v0", ["dead(leg_1)"])  # zero actions: the same pose, only the colour differs
    _, later = frames("faulty_ant-v0", ["dead(leg_1, start_step=50)"])
    red = np.array(FaultyParallelEnv.FAULT_RGBA[:3]) * 255
    changed = np.abs(dead.astype(int) - healthy).sum(axis=2) > 30
    assert changed.sum() > 20  # the leg's pixels
    assert np.abs(dead[changed].astype(float) - red).sum(axis=1).mean() < np.abs(
        healthy[changed].astype(float) - red).sum(axis=1).mean()  # redder than healthy there
    np.testing.assert_array_equal(later, healthy)  # not yet active: not coloured


def test_a_soccer_drive_fault_colours_its_player_and_players_are_named():
    _, plain = frames("soccer_twos-v0", None)
    _, drive = frames("soccer_twos-v0", ["dead(blue_striker.forward)"])
    assert (np.abs(drive.astype(int) - plain).sum(axis=2) > 30).sum() > 0
    env, follow = frames("soccer_twos-v0", None, camera="follow")
    assert follow.shape == (120, 160, 3) and not np.array_equal(follow, plain)
    with pytest.raises(ValueError, match="follow"):
        pz_faultyrobots.make("soccer_twos-v0", camera="side")


def test_captions_say_step_return_score_clock_and_faults():
    ant, frame = frames("faulty_ant-v0", ["weak(leg_2, magnitude=0.5)"])
    lines = caption(ant, 12.345)
    assert lines == ["step 3    return 12.3", "faults: weak(leg_2, magnitude=0.5)"]
    written = annotate(frame, lines)
    assert written.shape == frame.shape and written.dtype == np.uint8
    assert not np.array_equal(written[:30], frame[:30]) and np.array_equal(written[-20:], frame[-20:])
    soccer, _ = frames("soccer_twos-v0", None, steps=10)
    assert caption(soccer, 0.0) == ["blue 0 : 0 purple      1.0 s", "faults: none"]
