"""Stable-Baselines3 through the package's adapter: fixed opponents and the global state.

`pz_faultyrobots.wrappers.sb3.PettingZooVecEnv` makes every (env copy, agent) a slot of one SB3
`VecEnv`. Here the blue team of soccer twos is the slots (one shared PPO policy, with a one-hot
agent indicator so it can tell its striker from its goalie), and the purple team is *fixed*: the
scripted striker and goalkeeper act through ``others``. With ``state=True`` every slot's info
carries its copy's global state (``env.state()``: every position and velocity), as a centralised
critic would read it; the example prints its size. SB3 then trains as on any ``VecEnv``, and
the trained team plays seeded games against the same scripted team.

Usage::

    python examples/sb3_adapter.py [--steps 50000] [--copies 4] [--games 10] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--steps", type=int, default=50_000, help="env steps of training (all copies)")
    parser.add_argument("--copies", type=int, default=4, help="env copies stepped side by side")
    parser.add_argument("--games", type=int, default=10, help="games per pairing")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    add_tiny(parser, steps=512, copies=2, games=2)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)


from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

import pz_faultyrobots
from pz_faultyrobots.soccer.scripted import GoalkeeperHeuristic, StrikerHeuristic
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

ENV = dict(obs_type="vector", reward_mode="team", max_cycles=400, shaping=("ball_to_goal", "approach_ball"),
           shaping_roles=("striker", "goalie"))
BLUE = ["blue_striker", "blue_goalie"]


def make_env():
    return pz_faultyrobots.make("soccer_twos-v0", **ENV)


def scripted_purple(env) -> dict:
    """Purple's scripted striker and goalkeeper, reading the positions in ``env`` (their copy)."""
    return {"purple_striker": StrikerHeuristic(env, "purple_striker"),
            "purple_goalie": GoalkeeperHeuristic(env, "purple_goalie")}


def play(model, games: int, seed: int) -> dict:
    """``games`` seeded games of the trained blue team against the scripted purple team."""
    from pz_faultyrobots.wrappers.sb3 import SlotLayout

    env = make_env()
    layout = SlotLayout(env, BLUE, agent_indicator=True)
    purple = scripted_purple(env)
    record = {"won": 0, "drawn": 0, "lost": 0}
    for game in range(games):
        observations, _ = env.reset(seed=seed + game)
        while env.agents:
            rows = layout.observations(observations, [True, True])
            actions, _ = model.predict(rows, deterministic=True)
            joint = {a: layout.action(i, actions[i]) for i, a in enumerate(BLUE)}
            joint.update({a: p(observations[a]) for a, p in purple.items()})
            observations, *_ = env.step(joint)
        blue, other = env.score["blue"], env.score["purple"]
        record["won" if blue > other else "lost" if blue < other else "drawn"] += 1
    print(f"against the scripted team: won {record['won']}, drew {record['drawn']}, lost {record['lost']}")
    return record


def main(argv=None) -> dict:
    args = parse(build_parser(), argv)

    # `others` as a factory: each copy's scripted players read that copy's positions.
    venv = VecMonitor(PettingZooVecEnv([make_env] * args.copies, agents=BLUE, others=scripted_purple,
                                       agent_indicator=True, state=True))
    venv.seed(args.seed)
    obs = venv.reset()
    state = venv.venv.reset_infos[0]["state"]
    print(f"{venv.num_envs} slots ({args.copies} copies x {len(BLUE)} blue players), {obs.shape[1]} observation "
          f"values each, a global state of {state.shape[0]} values per copy in every slot's info")
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=5, seed=args.seed, verbose=0)
    model.learn(args.steps * len(BLUE))  # SB3 counts slot steps
    venv.close()
    return play(model, args.games, args.seed)


if __name__ == "__main__":
    main()
