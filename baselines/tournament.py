"""Soccer twos tournaments: every pair of teams plays seeded games on both sides.

A *team* plays both players of one side (blue or purple) of :mod:`soccer twos
<pz_faultyrobots.soccer.soccer_twos>`:

* ``scripted`` — the striker and goalkeeper heuristics of :mod:`pz_faultyrobots.soccer.scripted`;
* ``random`` — uniformly random actions (seeded);
* a learner's checkpoint (or run directory, for its ``checkpoints/final.zip``) — its policy acts
  for both players in one batched call, on the same slot observations it trained on (observations
  are team-relative, so a policy trained as blue plays purple too).

:func:`play_games` plays a list of seeded games and :func:`tally` turns them into the pairings'
records: wins, draws and losses of the first team against the second (both sides pooled), the win
rate over decided games with its Wilson 95% interval (:func:`wilson`), and goals. :func:`ratings`
rates the teams with OpenSkill's Plackett–Luce model (Joshi 2023; Weng & Lin 2011), replaying the
games in their seeded order: a maintained library (TrueSkill's Python package has had no release
since 2018), and it rates draws, which Elo's usual implementations leave out.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

SIDES = ("blue", "purple")
BUILT_IN = ("scripted", "random")


def wilson(successes: int, trials: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval (Wilson 1927) of a proportion; ``(0, 1)`` when there are no trials."""
    if trials < 0 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclasses.dataclass(frozen=True)
class Game:
    """One game's result: ``blue`` and ``purple`` name the teams, goals from each side's view."""

    blue: str
    purple: str
    seed: int
    goals_blue: int
    goals_purple: int
    steps: int = 0

    @property
    def winner(self) -> str | None:
        if self.goals_blue == self.goals_purple:
            return None
        return self.blue if self.goals_blue > self.goals_purple else self.purple


@dataclasses.dataclass
class Record:
    """``a``'s record against ``b`` over every game they played, on either side."""

    a: str
    b: str
    wins: int = 0
    draws: int = 0
    losses: int = 0
    goals_for: int = 0
    goals_against: int = 0

    @property
    def games(self) -> int:
        return self.wins + self.draws + self.losses

    @property
    def decided(self) -> int:
        return self.wins + self.losses

    @property
    def win_rate(self) -> float | None:
        """Wins over decided games (``None``: every game a draw)."""
        return self.wins / self.decided if self.decided else None

    @property
    def win_rate_ci(self) -> tuple[float, float]:
        return wilson(self.wins, self.decided)

    def share_ci(self, kind: str) -> tuple[float, float]:
        """Wilson interval of the share of all games that were ``kind`` (wins, draws or losses)."""
        return wilson(getattr(self, kind), self.games)


def tally(games) -> dict[tuple[str, str], Record]:
    """Every ordered pair's :class:`Record`; ``(a, b)`` and ``(b, a)`` are mirror images."""
    out: dict[tuple[str, str], Record] = {}
    for g in games:
        for me, other, mine, theirs in ((g.blue, g.purple, g.goals_blue, g.goals_purple),
                                        (g.purple, g.blue, g.goals_purple, g.goals_blue)):
            r = out.setdefault((me, other), Record(me, other))
            r.goals_for += mine
            r.goals_against += theirs
            if mine > theirs:
                r.wins += 1
            elif mine < theirs:
                r.losses += 1
            else:
                r.draws += 1
    return out


def ratings(games, names) -> dict[str, dict]:
    """OpenSkill Plackett–Luce ratings after the games in order: ``mu``, ``sigma`` and the
    conservative ``ordinal`` (mu − 3 sigma), per team."""
    from openskill.models import PlackettLuce

    model = PlackettLuce()
    rated = {n: model.rating(name=n) for n in names}
    for g in games:
        ranks = [0, 0] if g.winner is None else ([0, 1] if g.winner == g.blue else [1, 0])
        [[rated[g.blue]], [rated[g.purple]]] = model.rate([[rated[g.blue]], [rated[g.purple]]], ranks=ranks)
    return {n: {"mu": r.mu, "sigma": r.sigma, "ordinal": r.ordinal()} for n, r in rated.items()}


def schedule(names, games: int, seed: int = 0) -> list[tuple[str, str, int]]:
    """Every pair plays ``games`` games with each on the blue side: ``(blue, purple, seed)``,
    the seeds distinct and fixed by ``seed``."""
    if games < 1:
        raise ValueError(f"games must be at least 1, got {games}")
    names = list(names)
    if len(set(names)) != len(names) or len(names) < 2:
        raise ValueError(f"a tournament needs at least two distinct teams, got {names}")
    out, k = [], 0
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            for blue, purple in ((a, b), (b, a)):
                for _ in range(games):
                    out.append((blue, purple, seed * 1_000_003 + k))
                    k += 1
    return out


# -- teams -----------------------------------------------------------------------------------------
class ScriptedTeam:
    """The scripted striker and goalkeeper of ``side``."""

    def __init__(self, env, side: str):
        from pz_faultyrobots.soccer.scripted import scripted_team

        self.players = scripted_team(env, [f"{side}_striker", f"{side}_goalie"])

    def act(self, observations: dict) -> dict:
        return {a: p(observations.get(a)) for a, p in self.players.items() if a in observations}


class RandomTeam:
    """Uniformly random actions for both players of ``side``, seeded."""

    def __init__(self, env, side: str, seed: int = 0):
        from pz_faultyrobots.soccer.scripted import RandomPlayer

        self.players = {f"{side}_{role}": RandomPlayer(env, f"{side}_{role}", seed=seed + k)
                        for k, role in enumerate(("striker", "goalie"))}

    def act(self, observations: dict) -> dict:
        return {a: p(observations.get(a)) for a, p in self.players.items() if a in observations}


class PolicyTeam:
    """A trained policy playing both players of ``side``: one deterministic ``predict`` for the
    two, on the slot observations of the adapter it trained through."""

    def __init__(self, policy, env, side: str, agent_indicator: bool = False):
        from pz_faultyrobots.wrappers.sb3 import SlotLayout

        self.policy = policy
        self.layout = SlotLayout(env, [f"{side}_striker", f"{side}_goalie"], agent_indicator)

    def act(self, observations: dict) -> dict:
        alive = [a in observations for a in self.layout.agents]
        rows = self.layout.observations(observations, alive)
        actions, _ = self.policy.predict(rows, deterministic=True)
        return {a: self.layout.action(i, actions[i]) for i, a in enumerate(self.layout.agents) if alive[i]}


def resolve(spec: str) -> str:
    """A team name as given: ``scripted``, ``random``, a checkpoint ``.zip``, ``pretrained:<name>``
    or a run directory (its ``checkpoints/final.zip``); raises ``FileNotFoundError``/``ValueError``
    naming the choices."""
    if spec in BUILT_IN:
        return spec
    if spec.startswith("pretrained:"):
        from baselines.common.zoo import resolve as resolve_pretrained

        return resolve_pretrained(spec)
    if os.path.isdir(spec):
        path = os.path.join(spec, "checkpoints", "final.zip")
        if not os.path.exists(path):
            raise FileNotFoundError(f"{spec} is a directory without checkpoints/final.zip (a run directory?)")
        return path
    if os.path.exists(spec):
        return spec
    raise ValueError(f"unknown team {spec!r}: give {' or '.join(BUILT_IN)}, a checkpoint .zip, pretrained:<name> "
                     "or a run directory")


def make_team(spec: str, env, side: str, seed: int = 0, loaded: dict | None = None):
    """The team ``spec`` (see :func:`resolve`) on ``side`` of ``env``; ``loaded`` caches policies."""
    if spec == "scripted":
        return ScriptedTeam(env, side)
    if spec == "random":
        return RandomTeam(env, side, seed)
    from baselines.policies import load_policy

    loaded = {} if loaded is None else loaded
    if spec not in loaded:
        loaded[spec] = load_policy(spec)
    policy, meta = loaded[spec]
    indicator = bool(meta.get("configs", {}).get("EnvConfig", {}).get("agent_indicator", False))
    return PolicyTeam(policy, env, side, indicator)


def play(env, blue, purple, seed: int, names: tuple[str, str], frames: list | None = None) -> Game:
    """One game of ``blue`` against ``purple`` (teams with ``act``) from ``env.reset(seed=seed)``;
    ``frames``: a list to append every rendered frame to (an env with ``render_mode="rgb_array"``),
    captioned with the teams, the score and the clock."""
    from baselines.common.video import annotate, caption

    observations, _ = env.reset(seed=seed)
    if frames is not None:
        frames.append(annotate(env.render(), [f"{names[0]} (blue) vs {names[1]} (purple)", *caption(env, 0.0)]))
    steps = 0
    while env.agents:
        actions = {**blue.act(observations), **purple.act(observations)}
        observations, _, _, _, _ = env.step(actions)
        steps += 1
        if frames is not None:
            frames.append(annotate(env.render(), [f"{names[0]} (blue) vs {names[1]} (purple)", *caption(env, 0.0)]))
    score = env.unwrapped.score
    return Game(names[0], names[1], seed, int(score["blue"]), int(score["purple"]), steps)


def play_games(matches, env_kwargs: dict | None = None, faults=None) -> list[Game]:
    """Play ``matches`` (``(blue spec, purple spec, seed)``, as :func:`schedule` gives) on one env
    built with ``env_kwargs`` (and ``faults``: a player's drive dying, say)."""
    import pz_faultyrobots

    kwargs = dict(env_kwargs or {})
    if faults:
        kwargs["faults"] = list(faults)
    env = pz_faultyrobots.make("soccer_twos-v0", **kwargs)
    loaded: dict = {}
    games = []
    for blue, purple, seed in matches:
        games.append(play(env, make_team(resolve(blue), env, "blue", seed, loaded),
                          make_team(resolve(purple), env, "purple", seed + 1, loaded), seed, (blue, purple)))
    env.close()
    return games


def standings(games, names) -> list[dict]:
    """Per team, over all its games: wins, draws, losses, win rate over decided games and its Wilson
    interval — report 002's Table 1, with intervals — best first."""
    rows = []
    records = tally(games)
    for n in names:
        mine = [r for (a, _), r in records.items() if a == n]
        wins, draws, losses = (sum(getattr(r, k) for r in mine) for k in ("wins", "draws", "losses"))
        decided = wins + losses
        rows.append({"team": n, "games": wins + draws + losses, "wins": wins, "draws": draws, "losses": losses,
                     "win_rate": wins / decided if decided else None, "win_rate_ci": wilson(wins, decided)})
    return sorted(rows, key=lambda r: (-1 if r["win_rate"] is None else r["win_rate"], r["wins"]), reverse=True)


def win_matrix(games, names) -> np.ndarray:
    """``M[i, j]``: team i's win rate over decided games against team j (NaN-free: −1 where every
    game was a draw, for the heatmap to grey out; the diagonal −1 too)."""
    records = tally(games)
    m = -np.ones((len(names), len(names)))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            r = records.get((a, b))
            if r is not None and r.win_rate is not None:
                m[i, j] = r.win_rate
    return m


# -- a whole tournament ----------------------------------------------------------------------------
#: env options that change what a policy sees or sends: contestants must agree on them
SPACE_OPTIONS = ("action_type", "obs_type", "frame_stack", "ray_length", "fault_observation", "vector_scale")


def _space_options(env_kwargs: dict) -> dict:
    """The options among ``env_kwargs`` that shape observations or actions, those at the env's
    defaults left out (a run that spelled a default out meets one that did not)."""
    import inspect

    from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv

    defaults = {k: p.default for k, p in inspect.signature(SoccerTwosEnv.__init__).parameters.items()}
    return {k: v for k, v in env_kwargs.items() if k in SPACE_OPTIONS and v != defaults.get(k)}


def team_names(specs) -> list[str]:
    """Short unique names: built-in teams as they are, a run directory's or checkpoint's name."""
    names = []
    for spec in specs:
        if spec in BUILT_IN:
            name = spec
        else:
            path = os.path.normpath(spec)
            name = os.path.basename(path)
            if name.endswith(".zip"):
                run = os.path.basename(os.path.dirname(os.path.dirname(path)))
                name = f"{run}/{name[:-4]}" if run else name[:-4]
        base, k = name, 2
        while name in names:
            name, k = f"{base} ({k})", k + 1
        names.append(name)
    return names


def env_options(specs, max_cycles: int) -> dict:
    """The soccer env every game is played on: the learned contestants' observation and action
    options (which must agree), ``max_cycles``, and ``terminate_on_goal`` (a game is won by the
    first goal, as in training)."""
    from baselines.common.checkpoint import read_checkpoint

    options, source = {}, None
    for spec in specs:
        if spec in BUILT_IN:
            continue
        configs = read_checkpoint(resolve(spec)).get("configs", {})
        env_cfg = configs.get("EnvConfig", {})
        if env_cfg.get("env_id", "soccer_twos-v0") != "soccer_twos-v0":
            raise ValueError(f"{spec} was trained on {env_cfg.get('env_id')}, not soccer_twos-v0")
        mine = _space_options(env_cfg.get("env_kwargs", {}))
        if source is not None and mine != options:
            raise ValueError(f"{spec} and {source} were trained on different soccer observations or actions "
                             f"({mine} vs {options}): they cannot meet in one game")
        options, source = mine, spec
    return {**options, "max_cycles": max_cycles}


def check_env(env_kwargs: dict, faults=None) -> None:
    """Build the tournament's env once with its options and ``faults`` before any game: an unknown
    fault target (say ``dead(leg_1)`` on soccer) is a ``ValueError`` naming the valid ones now, not
    in a worker process after the first games."""
    import pz_faultyrobots

    kwargs = dict(env_kwargs or {})
    if faults:
        kwargs["faults"] = list(faults)
    pz_faultyrobots.make("soccer_twos-v0", **kwargs).close()


def _play_chunk(args):
    matches, env_kwargs, faults = args
    import torch

    torch.set_num_threads(1)
    return play_games(matches, env_kwargs, faults)


def run_tournament(specs, games: int, out_dir: str, seed: int = 0, max_cycles: int = 400, faults=None,
                   jobs: int = 1, video: bool = True, video_teams=None) -> dict:
    """Every pair of ``specs`` plays ``games`` seeded games on each side (in ``jobs`` processes);
    writes into ``out_dir``: ``games.csv``, ``tournament.md`` (standings in report 002's Table 1
    form with Wilson intervals, every pairing's record, OpenSkill ratings), ``win_rates.png`` (the
    heatmap), ``tournament.json``, and with ``video`` an mp4 of each pairing's first game (only of
    the pairings between two of ``video_teams``, team names as :func:`team_names` gives, if given)."""
    import concurrent.futures
    import csv
    import json
    import multiprocessing

    names = team_names(specs)
    by_name = dict(zip(names, specs))
    env_kwargs = env_options(specs, max_cycles)
    if video_teams is not None and not set(video_teams) <= set(names):
        raise ValueError(f"video_teams {sorted(set(video_teams) - set(names))} are not among the teams {names}")
    matches = schedule(names, games, seed)
    check_env(env_kwargs, faults)
    spec_matches = [(by_name[b], by_name[p], s) for b, p, s in matches]
    jobs = max(1, min(jobs, len(matches)))
    if jobs == 1:
        played = play_games(spec_matches, env_kwargs, faults)
    else:
        chunks = [spec_matches[k::jobs] for k in range(jobs)]
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            parts = list(pool.map(_play_chunk, [(c, env_kwargs, faults) for c in chunks]))
        played = [None] * len(matches)
        for k, part in enumerate(parts):
            played[k::jobs] = part
    # named by the schedule, not by spec: one spec may enter twice (as "random" and "random (2)")
    results = [dataclasses.replace(g, blue=b, purple=p) for g, (b, p, _) in zip(played, matches)]
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "games.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["blue", "purple", "seed", "goals_blue", "goals_purple", "steps"])
        for g in results:
            writer.writerow([g.blue, g.purple, g.seed, g.goals_blue, g.goals_purple, g.steps])
    table = standings(results, names)
    rated = ratings(results, names)
    records = tally(results)
    heatmap = _heatmap(os.path.join(out_dir, "win_rates.png"), win_matrix(results, names), names)
    videos = {}
    if video:
        first = {}
        for (b, p, s), spec_match in zip(matches, spec_matches):
            key = tuple(sorted((b, p), key=names.index))
            if video_teams is not None and not (b in video_teams and p in video_teams):
                continue
            first.setdefault(key, (spec_match, (b, p)))
        for (a, b), (spec_match, pair) in first.items():
            videos[f"{a} vs {b}"] = _video(os.path.join(out_dir, "videos", _slug(f"{pair[0]}_vs_{pair[1]}")),
                                           spec_match, env_kwargs, faults)
    summary = {"teams": dict(zip(names, specs)), "games_per_side": games, "seed": seed, "env": env_kwargs,
               "faults": list(faults or []), "standings": table, "ratings": rated,
               "records": {f"{a} vs {b}": dataclasses.asdict(r) for (a, b), r in records.items()},
               "heatmap": heatmap, "videos": videos}
    with open(os.path.join(out_dir, "tournament.json"), "w") as f:
        json.dump(summary, f, indent=2)
    with open(os.path.join(out_dir, "tournament.md"), "w") as f:
        f.write(_markdown(summary, records, names))
    return summary


def _slug(text: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9._-]+", "_", text)


def _pct(ci) -> str:
    return f"[{ci[0]:.2f}, {ci[1]:.2f}]"


def _markdown(summary: dict, records: dict, names) -> str:
    lines = [f"# Tournament\n\n{summary['games_per_side']} games per pairing and side (seed {summary['seed']}), "
             f"env {summary['env']}" + (f", faults {summary['faults']}" if summary["faults"] else "") + ".\n",
             "## Standings (report 002's Table 1 form)\n",
             "| team | games | wins | draws | losses | win rate over decided games [95% Wilson] |", "|---|---:|---:|---:|---:|---|"]
    for r in summary["standings"]:
        rate = "n/a (no decided game)" if r["win_rate"] is None else f"{r['win_rate']:.2f} {_pct(r['win_rate_ci'])}"
        lines.append(f"| {r['team']} | {r['games']} | {r['wins']} | {r['draws']} | {r['losses']} | {rate} |")
    lines += ["", "## Pairings\n", "| team | opponent | W–D–L | win rate over decided [95% Wilson] | goals |",
              "|---|---|---|---|---|"]
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            r = records[(a, b)]
            rate = "n/a" if r.win_rate is None else f"{r.win_rate:.2f} {_pct(r.win_rate_ci)}"
            lines.append(f"| {a} | {b} | {r.wins}–{r.draws}–{r.losses} | {rate} | {r.goals_for}:{r.goals_against} |")
    lines += ["", "## Ratings (OpenSkill, Plackett–Luce; ordinal = mu − 3 sigma)\n", "| team | mu | sigma | ordinal |",
              "|---|---:|---:|---:|"]
    for n, r in sorted(summary["ratings"].items(), key=lambda kv: -kv[1]["ordinal"]):
        lines.append(f"| {n} | {r['mu']:.2f} | {r['sigma']:.2f} | {r['ordinal']:.2f} |")
    lines += ["", f"![win rates]({os.path.basename(summary['heatmap'])})", ""]
    for pairing, path in summary["videos"].items():
        lines.append(f"- first game of {pairing}: `{os.path.relpath(path, os.path.dirname(summary['heatmap']))}`")
    return "\n".join(lines) + "\n"


def _heatmap(path: str, matrix: np.ndarray, names) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1.2 * len(names) + 2, 1.0 * len(names) + 1.5))
    shown = np.ma.masked_less(matrix, 0)
    image = ax.imshow(shown, vmin=0, vmax=1, cmap="RdYlGn")
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, "—" if matrix[i, j] < 0 else f"{matrix[i, j]:.2f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xlabel("opponent")
    ax.set_ylabel("team")
    ax.set_title("win rate over decided games")
    fig.colorbar(image, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _video(stem: str, match, env_kwargs: dict, faults) -> str:
    """One game rendered (the camera following the ball, captioned) to ``stem.mp4`` (``.gif`` without imageio-ffmpeg)."""
    import pz_faultyrobots
    from baselines.common.plots import write_video

    blue, purple, seed = match
    kwargs = {**env_kwargs, "render_mode": "rgb_array", "width": 480, "height": 360, "camera": "follow"}
    if faults:
        kwargs["faults"] = list(faults)
    env = pz_faultyrobots.make("soccer_twos-v0", **kwargs)
    loaded: dict = {}
    frames: list = []
    play(env, make_team(resolve(blue), env, "blue", seed, loaded), make_team(resolve(purple), env, "purple", seed + 1, loaded),
         seed, (blue, purple), frames)
    fps = env.metadata["render_fps"]
    env.close()
    return write_video(stem, frames, fps)
