"""Soccer throughput, side by side in one process: raw MuJoCo, soccer twos, dm_control soccer.

* ``raw mj_step x5``: the physical limit — the soccer-twos model stepped 5 × 0.02 s per decision
  with the same drive commands as the env gets, nothing else (no rays, no rules).
* ``raw mj_step x5 + rays``: the same, plus the rays of all four players (``physics.rays()``:
  four ``mj_multiRay`` calls and their tagging) — with the two above, a step's cost splits into
  physics, rays and the rest (Python and NumPy: actions, rules, rewards, observations).
* ``soccer_twos rays`` / ``vector``: ours, random discrete actions (pre-drawn), 1000-step games.
* ``dm_control soccer 2v2 BOXHEAD``: ``dm_control.locomotion.soccer.load(team_size=2,
  walker_type=BOXHEAD)``, random actions; the peer (its control step is 0.025 s).

All count env steps per second. Every round times each contender once, back to back; a ratio is
the median over rounds of the two rates measured in the same round (the machine's speed drifts
between rounds, so neighbours in time make the fairer pair); best rounds are printed too.
Targets (issue 3): soccer twos (rays) >= 10x dm_control soccer and >= 40% of its physical limit.
The rows are written to ``benchmarks/results/soccer_throughput.json`` (``render_results.py`` puts
them in the docs).

Usage: ``python benchmarks/soccer_throughput.py [--steps 2000] [--rounds 7]``
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import pz_faultyrobots
from results import paired_ratio, write_result

EPISODE = 1000
LEVELS = np.array([0.0, 1.0, -1.0])


def random_choices(n_steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 3, size=(n_steps, 4, 3))


def bench_raw(choices, with_rays=False):
    env = pz_faultyrobots.make("soccer_twos-v0")
    env.reset(seed=0)
    model, data, physics = env.model, env.data, env.physics
    commands = LEVELS[choices].reshape(len(choices), 12)

    def run():
        for i, command in enumerate(commands):
            if i % EPISODE == 0:
                physics.reset(env.np_random, 1.0)
            data.ctrl[:] = command
            mujoco.mj_step(model, data, nstep=physics.substeps)
            if with_rays:
                physics.rays()

    return run


def bench_ours(choices, **kwargs):
    env = pz_faultyrobots.make("soccer_twos-v0", max_cycles=EPISODE, terminate_on_goal=False, **kwargs)
    env.reset(seed=0)
    dicts = [dict(zip(env.possible_agents, step)) for step in choices]

    def run():
        for i, actions in enumerate(dicts):
            if i % EPISODE == 0:
                env.reset()
            env.step(actions)

    return run


def bench_dm_control(n_steps):
    from dm_control.locomotion import soccer as dm_soccer

    env = dm_soccer.load(team_size=2, time_limit=EPISODE * 0.025, walker_type=dm_soccer.WalkerType.BOXHEAD)
    specs = env.action_spec()
    rng = np.random.default_rng(0)
    actions = [[rng.uniform(s.minimum, s.maximum, s.shape) for s in specs] for _ in range(n_steps)]
    env.reset()

    def run():
        for step_actions in actions:
            if env.step(step_actions).last():
                env.reset()

    return run


def main(argv=None):
    parser = argparse.ArgumentParser(description="Soccer env-step throughput, ours vs peers.")
    parser.add_argument("--steps", type=int, default=2000, help="env steps per round (ours)")
    parser.add_argument("--peer-steps", type=int, default=300, help="env steps per round (dm_control)")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)
    choices = random_choices(args.steps)
    contenders = {
        "raw mj_step x5 (physical limit)": (bench_raw(choices), args.steps),
        "raw mj_step x5 + rays": (bench_raw(choices, with_rays=True), args.steps),
        "soccer_twos rays": (bench_ours(choices), args.steps),
        "soccer_twos vector": (bench_ours(choices, obs_type="vector"), args.steps),
        "soccer_twos rays + shaping": (bench_ours(choices, shaping=("ball_seen", "face_ball")), args.steps),
        "soccer_twos rays + faults": (
            bench_ours(choices, faults=["dead(blue_striker)", "sensor_noise(purple_goalie)"]), args.steps
        ),
        "dm_control soccer 2v2 BOXHEAD": (bench_dm_control(args.peer_steps), args.peer_steps),
    }
    best = {name: 0.0 for name in contenders}
    rounds = []  # per round, every contender's rate: ratios within a round pair neighbours in time
    for _ in range(args.rounds):
        rates = {}
        for name, (run, n) in contenders.items():
            start = time.perf_counter()
            run()
            rates[name] = n / (time.perf_counter() - start)
            best[name] = max(best[name], rates[name])
        rounds.append(rates)

    limit, peer, ours = "raw mj_step x5 (physical limit)", "dm_control soccer 2v2 BOXHEAD", "soccer_twos rays"
    rows = {
        name: {"best": best[name], "x_peer": paired_ratio(rounds, name, peer),
               "of_limit": paired_ratio(rounds, name, limit)}
        for name in contenders
    }

    def microseconds(slower, faster=None):
        """Median over rounds of the time per step ``slower`` takes beyond ``faster``."""
        return float(np.median([1e6 / r[slower] - (1e6 / r[faster] if faster else 0.0) for r in rounds]))

    step_cost_us = {
        "physics": microseconds(limit),
        "rays": microseconds("raw mj_step x5 + rays", limit),
        "rest": microseconds(ours, "raw mj_step x5 + rays"),
        "step": microseconds(ours),
    }

    print(f"{'contender':<36} {'steps/s':>9} {'x dm_control':>13} {'% of limit':>11}")
    print(f"{'':<36} {'(best)':>9} {'(median)':>13} {'(median)':>11}")
    for name, row in rows.items():
        print(f"{name:<36} {row['best']:9.0f} {row['x_peer']['median']:12.1f}x "
              f"{100 * row['of_limit']['median']:10.1f}%")
    print()
    print(f"soccer_twos rays / dm_control soccer = {rows[ours]['x_peer']['median']:.1f}x  (target >= 10x)")
    print(f"soccer_twos rays / physical limit    = {100 * rows[ours]['of_limit']['median']:.1f}%  (target >= 40%)")
    print(f"  (ratios: median over {args.rounds} rounds of the rates measured in the same round;")
    print(f"   from the best rounds instead: {best[ours] / best[peer]:.1f}x and {100 * best[ours] / best[limit]:.1f}%)")
    print("a step of soccer_twos rays, in µs: " + ", ".join(f"{k} {v:.0f}" for k, v in step_cost_us.items()))
    path = write_result("soccer_throughput", {
        "settings": {"steps": args.steps, "peer_steps": args.peer_steps, "rounds": args.rounds,
                     "episode_steps": EPISODE},
        "unit": "env steps/s",
        "limit": limit, "peer": peer, "ours": ours,
        "targets": {"x_peer": 10.0, "of_limit": 0.40},
        "contenders": rows,
        "step_cost_us": step_cost_us,
        "rounds": rounds,
    })
    print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
