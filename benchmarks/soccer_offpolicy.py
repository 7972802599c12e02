"""Off-policy learners on soccer twos: a blue team trained against a random purple team.

MADDPG (discrete actions, critics on ``state()``) and MQF (continuous actions, VDN), and with
``--algos ... maac`` MAAC (discrete actions, the official batch and update schedule), each train
the two blue players for ``--env-steps`` env steps (summed over 4 env copies), against purple
players that act uniformly at random (``PettingZooVecEnv(agents=blue, others=purple)``).
Observations are the 27-value vectors, 3 frames; rewards are the ``roles`` table plus ``ball_seen`` and ``face_ball``
shaping for both roles, multiplied by ``--reward-scale`` (1000) for the learners (the shaping
terms are ±0.0002 per step; at scale 1 neither learner moved off random play in 100k steps).
About 15 minutes per learner at the default 500k steps on 2 cores.

Each trained team then plays ``--games`` seeded games (500 steps at most) against random
purple players. So do a random blue team and the scripted striker + goalkeeper. Reported per
team: wins, losses and draws, goals for and against, and the share of steps on which a blue
player's centre ray sees the ball.

Writes ``benchmarks/results/soccer_offpolicy.json`` (through ``results.write_result``), which
``render_results.py`` renders into the README and ``docs/results.md``.

Usage: ``python benchmarks/soccer_offpolicy.py [--env-steps 500000] [--games 30] [--seed 0] [--reward-scale 1000]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np
import torch

import pz_faultyrobots
from baselines import maac, maddpg, mqf
from baselines.common.loop import run_learner
from pz_faultyrobots.soccer.scripted import GoalkeeperHeuristic, RandomPlayer, StrikerHeuristic
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv
from results import write_result

BLUE, PURPLE = ("blue_striker", "blue_goalie"), ("purple_striker", "purple_goalie")


OBS_TYPE = {"obs_type": "vector"}  # --obs-type sets it for the whole run


def make_env(action_type: str, max_cycles: int = 1000):
    return pz_faultyrobots.make("soccer_twos-v0", action_type=action_type, max_cycles=max_cycles,
                                shaping=("ball_seen", "face_ball"), shaping_roles=("striker", "goalie"), **OBS_TYPE)


def action_type_of(algo: str) -> str:
    return "continuous" if algo == "mqf" else "discrete"


def config_of(algo: str, reward_scale: float):
    common = {"buffer_size": 200_000, "reward_scale": reward_scale}
    if algo == "maac":  # the official batch (1024) and update schedule
        return maac, maac.MAACConfig(**common)
    if algo == "maddpg":
        return maddpg, maddpg.MADDPGConfig(batch_size=256, **common)
    return mqf, mqf.MQFConfig(batch_size=256, **common)


def train(algo: str, env_steps: int, seed: int, reward_scale: float):
    action_type = action_type_of(algo)
    probe = make_env(action_type)
    others = {agent: RandomPlayer(probe, agent, seed=seed + k) for k, agent in enumerate(PURPLE)}
    module, config = config_of(algo, reward_scale)
    state = module.venv_state(config)
    venv = PettingZooVecEnv([lambda: make_env(action_type)] * 4, agents=list(BLUE), others=others, state=state)
    learner = module.make_learner(config, venv, seed=seed)
    start = time.time()
    steps = env_steps // venv.n_copies
    returns = run_learner(learner, venv, steps, seed)
    rate = steps * venv.n_copies / (time.time() - start)
    return learner, returns, rate


def learned_team(learner, env):
    """The blue players' actions from the learner, noise-free (both at once)."""
    def act(observations):
        obs = np.stack([observations[a] for a in BLUE])[None]
        choices = learner.env_actions(learner.act(obs, noise=0.0))  # choices, or the env's box
        return dict(zip(BLUE, choices[0]))
    return act


def scripted_team(env):
    striker, goalie = StrikerHeuristic(env, BLUE[0]), GoalkeeperHeuristic(env, BLUE[1])
    return lambda observations: {BLUE[0]: striker(observations[BLUE[0]]), BLUE[1]: goalie(observations[BLUE[1]])}


def random_team(env, seed):
    players = [RandomPlayer(env, a, seed=seed + k) for k, a in enumerate(BLUE)]
    return lambda observations: {a: p() for a, p in zip(BLUE, players)}


def play(env, blue, games: int, seed: int) -> dict:
    """``games`` seeded games of ``blue`` (observations -> blue actions) against random purple."""
    purple = [RandomPlayer(env, a, seed=seed + 100 + k) for k, a in enumerate(PURPLE)]
    wins = losses = goals_for = goals_against = facing = steps = 0
    for game in range(games):
        observations, _ = env.reset(seed=seed + game)
        while env.agents:
            actions = {**blue(observations), **{a: p() for a, p in zip(PURPLE, purple)}}
            observations, _, _, _, infos = env.step(actions)
            facing += sum(infos[a]["reward_face_ball"] > 0 for a in BLUE)
            steps += 1
        score = env.unwrapped.score
        goals_for, goals_against = goals_for + score["blue"], goals_against + score["purple"]
        wins, losses = wins + (score["blue"] > score["purple"]), losses + (score["blue"] < score["purple"])
    return {"wins": int(wins), "losses": int(losses), "draws": int(games - wins - losses),
            "goals_for": int(goals_for), "goals_against": int(goals_against),
            "facing_ball": float(facing / max(1, 2 * steps))}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env-steps", type=int, default=500_000)
    parser.add_argument("--games", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algos", nargs="+", default=["maddpg", "mqf"], choices=["maddpg", "mqf", "maac"])
    parser.add_argument("--reward-scale", type=float, default=1000.0,
                        help="the learners' reward scale (the shaping terms are +-0.0002 per step)")
    parser.add_argument("--obs-type", default="vector", choices=["vector", "rays"], help="the players' observations")
    parser.add_argument("--name", default="soccer_offpolicy", help="result file name in benchmarks/results/")
    args = parser.parse_args(argv)
    OBS_TYPE["obs_type"] = args.obs_type
    torch.set_num_threads(1)
    load_before = os.getloadavg()[0]
    rows = {}
    for algo in args.algos:
        start = time.time()
        learner, returns, rate = train(algo, args.env_steps, args.seed, args.reward_scale)
        wall = time.time() - start
        env = make_env(action_type_of(algo), max_cycles=500)
        tenth = max(1, len(returns) // 10)
        rows[algo] = {
            **play(env, learned_team(learner, env), args.games, 10_000 + args.seed),
            "train": {"episodes": len(returns), "return_first10": float(np.mean(returns[:tenth])),
                      "return_last10": float(np.mean(returns[-tenth:])), "env_steps_per_s": float(rate),
                      "wall_s": wall},
        }
    env = make_env("discrete", max_cycles=500)
    rows["random"] = play(env, random_team(env, args.seed), args.games, 10_000 + args.seed)
    rows["scripted"] = play(env, scripted_team(env), args.games, 10_000 + args.seed)
    print(f"{args.games} games of at most 500 steps against random purple players; "
          f"training: {args.env_steps} env steps, seed {args.seed}, reward scale {args.reward_scale:g}")
    print(f"{'blue team':<18} {'W-D-L':>9} {'goals':>8} {'facing ball':>12}")
    for name, r in rows.items():
        t = r.get("train")
        train_note = (f"{t['episodes']} episodes, return first/last 10% {t['return_first10']:.3f} / "
                      f"{t['return_last10']:.3f}, {t['env_steps_per_s']:.0f} env steps/s") if t else ""
        print(f"{name:<18} {r['wins']:>3}-{r['draws']}-{r['losses']:<3} {r['goals_for']:>3}:{r['goals_against']:<4} "
              f"{100 * r['facing_ball']:11.1f}%  {train_note}")
    path = write_result(args.name, {
        "settings": {"env_steps": args.env_steps, "games": args.games, "seed": args.seed,
                     "reward_scale": args.reward_scale, "copies": 4, "max_cycles_train": 1000,
                     "max_cycles_games": 500, "obs_type": args.obs_type, "shaping": ["ball_seen", "face_ball"],
                     "batch_size": 256, "buffer_size": 200_000, "algos": args.algos,
                     "configs": {a: dataclasses.asdict(config_of(a, args.reward_scale)[1]) for a in args.algos}},
        "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        "teams": rows,
    })
    print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
