"""Env-step throughput, side by side in one process: raw MuJoCo, MaMuJoCo, the faulty ant.

Every contender replays the same pre-drawn random actions from the same seeded initial states,
with episodes of the same length (no early termination), so each does the same physics. Every
round times each contender once, back to back; a ratio is the median over rounds of the two rates
measured in the same round (the machine's speed drifts between rounds, so neighbours in time make
the fairer pair); each contender's best round is printed too. Steps/s counts env steps
(``frame_skip`` = 5 physics steps each). The rows are written to
``benchmarks/results/env_throughput.json`` (``render_results.py`` puts them in the docs).

* ``raw mj_step x5``: the physical limit — ``data.ctrl[:] = a; mj_step(model, data, nstep=5)``
  on the very model the faulty ant simulates, nothing else.
* ``gymnasium Ant-v5``: the single-agent env our physics reproduces.
* ``MaMuJoCo Ant 4x2``: ``mamujoco_v1.parallel_env("Ant", "4x2", agent_obsk=1)``, the peer.
* ``faulty_ant <partition>``: ours, without and with faults.

Targets (issue 2): faulty ant 4x2 >= 1.5x MaMuJoCo 4x2 and >= 70% of the physical limit; an
active fault costs <= 10%.

Usage: ``python benchmarks/env_throughput.py [--steps 2000] [--rounds 5]``
"""

from __future__ import annotations

import argparse
import time
import warnings

import gymnasium
import mujoco
import numpy as np

import pz_faultyrobots
from results import paired_ratio, write_result

EPISODE = 500  # steps per episode for every contender
KWARGS = {"terminate_when_unhealthy": False}


def ant_actions(n_steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n_steps, 8))


def per_agent(env, actions: np.ndarray) -> list[dict]:
    """Split global (data.ctrl-order) actions into the per-agent dicts of a partitioned env."""
    index = {agent: [env.layout.actuator_of_joint[j] for j in joints] for agent, joints in env.agent_actuators.items()}
    return [{agent: row[idx] for agent, idx in index.items()} for row in actions]


def replay(env, step_inputs):
    """A closure stepping ``env`` through ``step_inputs``, resetting every ``EPISODE`` steps."""

    def run():
        for i, step_input in enumerate(step_inputs):
            if i % EPISODE == 0:
                env.reset()
            env.step(step_input)

    return run


def bench_raw(actions):
    env = pz_faultyrobots.make("faulty_ant-v0", **KWARGS)  # for the same model and initial states
    env.reset(seed=0)
    model, data, physics = env.model, env.data, env.physics

    def run():
        for i, row in enumerate(actions):
            if i % EPISODE == 0:
                physics.reset(env.np_random)
            data.ctrl[:] = row
            mujoco.mj_step(model, data, nstep=5)

    return run


def bench_gymnasium(actions):
    env = gymnasium.make("Ant-v5", max_episode_steps=EPISODE, **KWARGS)
    env.reset(seed=0)
    return replay(env, actions)


def bench_mamujoco(actions):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from gymnasium_robotics import mamujoco_v1
        from gymnasium_robotics.envs.multiagent_mujoco.obsk import get_parts_and_edges

    env = mamujoco_v1.parallel_env("Ant", "4x2", agent_obsk=1, max_episode_steps=EPISODE, **KWARGS)
    env.reset(seed=0)
    parts, _, _ = get_parts_and_edges("Ant", "4x2")
    index = {f"agent_{i}": [node.act_ids for node in group] for i, group in enumerate(parts)}
    return replay(env, [{agent: row[idx] for agent, idx in index.items()} for row in actions])


def bench_faulty(actions, partition, faults=None):
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, faults=faults, max_cycles=EPISODE, **KWARGS)
    env.reset(seed=0)
    return replay(env, per_agent(env, actions))


def main(argv=None):
    parser = argparse.ArgumentParser(description="Env-step throughput of the faulty ant and its peers.")
    parser.add_argument("--steps", type=int, default=2000, help="env steps per round")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    actions = ant_actions(args.steps)
    contenders = {
        "raw mj_step x5 (physical limit)": bench_raw(actions),
        "gymnasium Ant-v5 (1 agent)": bench_gymnasium(actions),
        "MaMuJoCo Ant 4x2": bench_mamujoco(actions),
        "faulty_ant 2x4": bench_faulty(actions, "2x4"),
        "faulty_ant 4x2": bench_faulty(actions, "4x2"),
        "faulty_ant 8x1": bench_faulty(actions, "8x1"),
        "faulty_ant 4x2 + dead(leg_1)": bench_faulty(actions, "4x2", ["dead(leg_1)"]),
        "faulty_ant 4x2 + noisy(leg_2) + sensor_noise(leg_3)": bench_faulty(
            actions, "4x2", ["noisy(leg_2)", "sensor_noise(leg_3)"]
        ),
        "faulty_ant 8x1 + dead(leg_1)": bench_faulty(actions, "8x1", ["dead(leg_1)"]),
    }
    best = {name: 0.0 for name in contenders}
    rounds = []  # per round, every contender's rate: ratios within a round pair neighbours in time
    for _ in range(args.rounds):
        rates = {}
        for name, run in contenders.items():
            start = time.perf_counter()
            run()
            rates[name] = args.steps / (time.perf_counter() - start)
            best[name] = max(best[name], rates[name])
        rounds.append(rates)

    limit, peer, ours = "raw mj_step x5 (physical limit)", "MaMuJoCo Ant 4x2", "faulty_ant 4x2"
    rows = {
        name: {"best": best[name], "x_peer": paired_ratio(rounds, name, peer),
               "of_limit": paired_ratio(rounds, name, limit)}
        for name in contenders
    }
    fault_costs = []
    for faulted, healthy in (
        ("faulty_ant 4x2 + dead(leg_1)", "faulty_ant 4x2"),
        ("faulty_ant 4x2 + noisy(leg_2) + sensor_noise(leg_3)", "faulty_ant 4x2"),
        ("faulty_ant 8x1 + dead(leg_1)", "faulty_ant 8x1"),
    ):
        kept = paired_ratio(rounds, faulted, healthy)
        fault_costs.append({"faulted": faulted, "healthy": healthy, "cost": 1 - kept["median"]})

    print(f"{'contender':<52} {'steps/s':>9} {'x MaMuJoCo':>11} {'% of limit':>11}")
    print(f"{'':<52} {'(best)':>9} {'(median)':>11} {'(median)':>11}")
    for name, row in rows.items():
        print(f"{name:<52} {row['best']:9.0f} {row['x_peer']['median']:10.2f}x "
              f"{100 * row['of_limit']['median']:10.1f}%")
    print()
    print(f"faulty_ant 4x2 / MaMuJoCo 4x2      = {rows[ours]['x_peer']['median']:.2f}x   (target >= 1.5x)")
    print(f"faulty_ant 4x2 / physical limit    = {100 * rows[ours]['of_limit']['median']:.1f}%  (target >= 70%)")
    for cost in fault_costs:
        print(f"fault cost, {cost['faulted']:<52} = {100 * cost['cost']:5.1f}%  (target <= 10%)")
    print(f"  (ratios: median over {args.rounds} rounds of the rates measured in the same round)")
    path = write_result("env_throughput", {
        "settings": {"steps": args.steps, "rounds": args.rounds, "episode_steps": EPISODE},
        "unit": "env steps/s",
        "limit": limit, "peer": peer, "ours": ours,
        "targets": {"x_peer": 1.5, "of_limit": 0.70, "fault_cost": 0.10},
        "contenders": rows,
        "fault_costs": fault_costs,
        "rounds": rounds,
    })
    print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
