"""Play a soccer-twos match between scripted teams and write a video of it, plus the score.

Each team is ``scripted`` (striker heuristic + goalkeeper heuristic), ``random``, or
``scripted-dead`` (scripted, with its striker's drive dying halfway through the match — the
fault model on a soccer player). Writes ``match.mp4`` (or ``match.gif`` where imageio-ffmpeg is
not installed) and ``score.txt`` into a new ``runs/soccer_match__<time>/``.

Usage::

    python examples/soccer_match.py [--blue scripted] [--purple random] [--steps 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

from _tiny import add_tiny, parse  # --tiny: the example's run of seconds (examples/_tiny.py)

import pz_faultyrobots
from pz_faultyrobots.soccer.scripted import GoalkeeperHeuristic, RandomPlayer, StrikerHeuristic

TEAM_KINDS = ("scripted", "random", "scripted-dead")


def team_players(env, team: str, kind: str, seed: int) -> dict:
    players = {}
    for agent in (f"{team}_striker", f"{team}_goalie"):
        if kind == "random":
            players[agent] = RandomPlayer(env, agent, seed=seed + len(players))
        elif agent.endswith("striker"):
            players[agent] = StrikerHeuristic(env, agent)
        else:
            players[agent] = GoalkeeperHeuristic(env, agent)
    return players


def new_run_dir(root: str, name: str) -> str:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path, suffix = os.path.join(root, f"{name}__{stamp}"), 1
    while os.path.exists(path):
        path, suffix = os.path.join(root, f"{name}__{stamp}_{suffix}"), suffix + 1
    os.makedirs(path)
    return path


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--blue", choices=TEAM_KINDS, default="scripted", help="blue's team")
    parser.add_argument("--purple", choices=TEAM_KINDS, default="scripted", help="purple's team")
    parser.add_argument("--steps", type=int, default=300, help="match length in decisions of 0.1 s")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and of the random players")
    parser.add_argument("--camera", choices=("broadcast", "top"), default="broadcast", help="the video's camera")
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("WIDTH", "HEIGHT"))
    parser.add_argument("--out", default="runs", help="parent folder of the outputs")
    add_tiny(parser, steps=12, size=(96, 72))
    args = parse(parser, argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    faults = [
        f"dead({team}_striker, start_step={args.steps // 2})"
        for team, kind in (("blue", args.blue), ("purple", args.purple))
        if kind == "scripted-dead"
    ]
    env = pz_faultyrobots.make(
        "soccer_twos-v0", max_cycles=args.steps, terminate_on_goal=False, faults=faults,
        render_mode="rgb_array", width=args.size[0], height=args.size[1], camera=args.camera,
    )
    players = {**team_players(env, "blue", args.blue, args.seed), **team_players(env, "purple", args.purple, args.seed + 10)}
    observations, _ = env.reset(seed=args.seed)
    frames = [env.render()]
    while env.agents:
        observations, _, _, _, _ = env.step({agent: players[agent](observations[agent]) for agent in env.agents})
        frames.append(env.render())
    env.close()

    import imageio.v2 as imageio

    out = new_run_dir(args.out, "soccer_match")
    try:
        import imageio_ffmpeg  # noqa: F401

        video = os.path.join(out, "match.mp4")
        imageio.mimwrite(video, frames, fps=env.metadata["render_fps"], macro_block_size=8)
    except ImportError:
        video = os.path.join(out, "match.gif")
        imageio.mimwrite(video, frames[::2], duration=2 / env.metadata["render_fps"])
    score = env.score
    line = f"blue ({args.blue}) {score['blue']} - {score['purple']} purple ({args.purple})"
    with open(os.path.join(out, "score.txt"), "w") as f:
        f.write(line + (f"\nfaults: {', '.join(faults)}\n" if faults else "\n"))
    print(line)
    print(f"wrote {video}")
    return {"score": score, "video": video}


if __name__ == "__main__":
    main()
