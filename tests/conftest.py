"""Shared fixtures and helpers for the test suite."""

import os
import warnings

# Headless rendering for the render tests (must be set before MuJoCo is imported).
os.environ.setdefault("MUJOCO_GL", "egl")
# pytest-xdist runs one worker per core: one torch thread each avoids oversubscribing the cores.
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

warnings.filterwarnings("ignore", message=".*AdroitHand.*")


def random_actions(env, rng):
    """Uniform float64 actions in each agent's box, for every agent of ``env``."""
    return {
        agent: rng.uniform(env.action_space(agent).low, env.action_space(agent).high).astype(np.float64)
        for agent in env.possible_agents
    }


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
