"""Soccer twos from Python: train a team by self-play, then hold a tournament.

Trains PPO by self-play (``baselines.ppo.train`` with a ``SelfPlayConfig``): per-role policies (a
striker model and a goalie model, ``mode="independent"``), Unity's team rewards, the dense
``ball_to_goal`` and ``approach_ball`` shaping terms and a kickoff curriculum (the ball starts
10 m towards the opponent goal and moves back to the centre over the first half of training).
Then the trained team, the scripted team and the random team play a tournament
(``baselines.tournament.run_tournament``: every pair, ``--games`` seeded games on each side) and
the standings are printed; ``tournament.md``, ``games.csv`` and ``win_rates.png`` go into the run
directory's ``tournament/``.

The default budget (200k env steps, a few minutes on 2 cores) shows the workflow; a team that
beats the scripted one needs far more (``benchmarks/soccer_study.py``).

Usage::

    python examples/soccer_selfplay.py [--steps 200000] [--games 10] [--seed 0] [--out runs]
"""

from __future__ import annotations

import argparse
import sys

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)


def build_parser() -> argparse.ArgumentParser:
    """The command line (argparse only: ``--help`` answers before the heavy imports)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000, help="env steps of training")
    parser.add_argument("--games", type=int, default=10, help="games per pair and side")
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, the envs and the faults")
    parser.add_argument("--out", default="runs", help="parent folder of the outputs")
    parser.add_argument("--no-video", action="store_true", help="no match videos")
    add_tiny(parser, steps=2048, games=1, no_video=True)
    return parser


if __name__ == "__main__" and {"-h", "--help"} & set(sys.argv[1:]):
    build_parser().print_help()  # before importing the libraries: seconds saved
    sys.exit(0)

import os

from baselines import ppo
from baselines.common.config import EnvConfig, RunConfig
from baselines.common.selfplay import SelfPlayConfig
from baselines.tournament import run_tournament


def main(argv=None) -> dict:
    args = parse(build_parser(), argv)

    env = EnvConfig(env_id="soccer_twos-v0", n_envs=8, agent_indicator=True, env_kwargs={
        "obs_type": "vector", "reward_mode": "team", "max_cycles": 400,
        "shaping": ["ball_to_goal", "approach_ball"], "shaping_roles": ["striker", "goalie"],
        "shaping_weights": {"ball_to_goal": 0.05}})
    run = RunConfig(total_timesteps=args.steps, mode="independent", seed=args.seed, runs_dir=args.out,
                    eval_episodes=5)
    selfplay = SelfPlayConfig(self_play=True, curriculum_advance=10.0, curriculum_steps=max(args.steps // 2, 1))
    config = ppo.PPOConfig(n_steps=128, batch_size=512, n_epochs=5, ent_coef=0.005, net_arch="128,128")
    run_dir = ppo.train(config, env, run, selfplay)

    summary = run_tournament([run_dir, "scripted", "random"], args.games, os.path.join(run_dir, "tournament"),
                             seed=args.seed, jobs=2, video=not args.no_video)
    print(f"{'team':<40} {'W':>4} {'D':>4} {'L':>4}  win rate (decided)")
    for row in summary["standings"]:
        rate = "" if row["win_rate"] is None else f"{row['win_rate']:.2f}"
        print(f"{row['team']:<40} {row['wins']:>4} {row['draws']:>4} {row['losses']:>4}  {rate}")
    print(f"wrote {os.path.join(run_dir, 'tournament', 'tournament.md')}")
    return summary


if __name__ == "__main__":
    main()
