"""Report 002's soccer runs scored again on fresh game seeds, with the best run chosen beforehand.

Issue 33 found that the soccer study's records (:mod:`soccer_study`: 10 seeded games per pair and
side, 20 a pairing) change with MuJoCo's minor version, and that the best run's record against the
scripted team shrinks towards ~0.45 on other game seeds, so the study's "best ≥ 0.50 against the
scripted team: met" is not robust. This script scores the study's committed runs again:

* **Which runs.** Every run of the tournament variant (``demos``, :data:`soccer_study.TOURNAMENT_VARIANTS`),
  seeds 0–2 of each learner (PPO, A2C, MADDPG, MAAC), from ``--archive``
  (``benchmarks/archives/soccer_study``: each run's policy-only ``checkpoints/final.zip``).
* **The best run, chosen before any fresh game** (:func:`selection_score`, :func:`select`): from the
  run's training-time evaluations only, ``evaluations.csv``, condition ``current``: every
  evaluation is 10 deterministic games of the learner's team (blue) against the *random* team
  (the run driver's ``_eval_opponents``: a self-play team is evaluated against the random team;
  never the scripted one), from ``env.reset`` seeded ``run seed + 10_000``. The score is the wins
  over the games pooled over the last :data:`LAST` (3) evaluations, where two rows at one env step
  count once (the later: the final evaluation of ``final.zip``, which an off-policy run writes again
  at the step of its last periodic one). Ties go to the wins pooled over all of the run's rows,
  then to the first run in learner order (PPO, A2C, MADDPG, MAAC) and seed order. Fractions are
  compared exactly. This picks each learner's best seed and the best run overall. A run continued
  after being killed keeps only its continuation's rows (``ppo__demos__s2`` from 300k env steps,
  ``a2c__demos__s0`` from 180k): the last three are always there, the tie-break sees fewer rows.
* **Fresh games** (:func:`fresh_matches`): every run plays the scripted team and the random team
  ``--games-per-side`` (50) games on each side, 100 a pairing, on the same game seeds for every
  run (common random numbers: the runs' records are paired), ``--seed-base`` (1,000,000) upwards
  in steps of 4 (the random team seeds its players' streams with ``seed … seed + 2``: no two games
  share one). The study's game seeds (:func:`study_seeds`) were 0–1,819 (its tournament), 10,000–10,009
  (the other variants), 20,000–20,004 (the broken-teammate round), 10,000 + s and below 20 (the
  training-time evaluations' and the training copies' first resets): the script refuses fresh seeds
  among them. Its demonstrations drew 120 reset seeds a run at random from ``[0, 2**31)`` (a
  chance below 1 in 10,000 that one of them is among the fresh ones).
  Games as the study played them (:func:`baselines.tournament.play_games`): first goal wins, 400
  steps at most, the runs' observation options, one process.
* **Records** (:func:`record_of`): per run and opponent wins, draws, losses, the win rate over
  decided games and over all games, each with its Wilson (1927) 95% interval; per learner the
  spread over its seeds (min, median, max of each rate) and its record pooled over seeds.
* **The verdict** (:func:`verdict`) on "the best learner's run wins ≥ 0.50 of its decided games
  against the scripted team": the selected best run's win rate over decided games and its Wilson
  interval on the fresh games: *met* if the interval's low end is ≥ 0.50, *not met* if its high end
  is below 0.50, else *undecided*; and whether the selection matches the run that scores best on
  the fresh games (per learner and overall).

Writes ``benchmarks/results/soccer_rescore.json`` (with the versions of MuJoCo, torch, numpy and
pz_faultyrobots the games were played under) and renders it into ``docs/results/soccer_rescore.md``;
``--render`` renders the existing result only, and says so when the MuJoCo installed then is not
the one the games were played under.

Usage: ``python benchmarks/soccer_rescore.py [--games-per-side 50] [--seed-base 1000000] [--last 3]
[--archive DIR] [--render]``
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import fractions
import json
import os
import statistics
import time

from soccer_study import LEARNERS, MAX_CYCLES, NAMES, TOURNAMENT_VARIANTS, run_name

OPPONENTS = ("scripted", "random")
SIDES = ("blue", "purple")
#: evaluations (last rows of ``evaluations.csv``) a run's selection score pools
LAST = 3
GAMES_PER_SIDE = 50
SEED_BASE = 1_000_000
#: between two fresh games' seeds: the random team seeds its two players ``seed``, ``seed + 1``
#: (blue) or ``seed + 1``, ``seed + 2`` (purple)
SEED_STRIDE = 4
#: the claim under test: the best run's win rate over decided games against the scripted team
THRESHOLD = 0.5
#: the seeds of the study's runs
RUN_SEEDS = (0, 1, 2)


# -- selection on training-time evaluations ------------------------------------------------------
def read_evaluations(path: str) -> list[dict]:
    """The ``current`` rows of a run's ``evaluations.csv`` in file order: ``env_step``,
    ``episodes`` and ``wins`` (``win_rate`` × ``episodes``, which must be a whole number)."""
    rows = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("condition") != "current":
                continue
            episodes, rate = int(row["episodes"]), float(row["win_rate"])
            wins = round(rate * episodes)
            if episodes < 1 or abs(rate * episodes - wins) > 1e-6:
                raise ValueError(f"{path}: win_rate {rate} over {episodes} episodes is not a count of wins")
            rows.append({"env_step": int(row["env_step"]), "episodes": episodes, "wins": wins})
    return rows


def _distinct_steps(rows: list[dict]) -> list[dict]:
    """One row per env step, the later of two (the final evaluation), in env-step order."""
    by_step = {}
    for row in rows:
        by_step[row["env_step"]] = row
    return [by_step[s] for s in sorted(by_step)]


def selection_score(rows: list[dict], last: int = LAST) -> dict:
    """A run's selection score from its evaluation rows (:func:`read_evaluations`): the wins over
    the games of its last ``last`` evaluations (one per env step), and over all of them."""
    if isinstance(last, bool) or not isinstance(last, int) or last < 1:
        raise ValueError(f"last must be a whole number >= 1, got {last!r}")
    distinct = _distinct_steps(rows)
    if len(distinct) < last:
        raise ValueError(f"a selection over the last {last} evaluations needs {last}, the run has {len(distinct)}")
    used = distinct[-last:]
    wins, games = sum(r["wins"] for r in used), sum(r["episodes"] for r in used)
    all_wins, all_games = sum(r["wins"] for r in distinct), sum(r["episodes"] for r in distinct)
    return {"env_steps": [r["env_step"] for r in used], "wins": wins, "games": games, "score": wins / games,
            "all_wins": all_wins, "all_games": all_games, "all_score": all_wins / all_games}


def select(scores: dict) -> str:
    """The name whose :func:`selection_score` is highest: last evaluations first, then all of them,
    then the first in ``scores``'s order (compared as exact fractions)."""
    if not scores:
        raise ValueError("nothing to select from")
    order = list(scores)

    def key(name):
        s = scores[name]
        return (fractions.Fraction(s["wins"], s["games"]), fractions.Fraction(s["all_wins"], s["all_games"]),
                -order.index(name))
    return max(order, key=key)


# -- fresh games ----------------------------------------------------------------------------------
def fresh_seeds(games_per_side: int, base: int = SEED_BASE, stride: int = SEED_STRIDE) -> dict:
    """``{(opponent, side of the run): [seed, ...]}``: ``games_per_side`` seeds each, every one distinct."""
    if isinstance(games_per_side, bool) or not isinstance(games_per_side, int) or games_per_side < 1:
        raise ValueError(f"games_per_side must be a whole number >= 1, got {games_per_side!r}")
    if base < 0 or stride < 3:
        raise ValueError(f"need seed base >= 0 and stride >= 3 (the random team's streams), got {base}, {stride}")
    out, k = {}, 0
    for opponent in OPPONENTS:
        for side in SIDES:
            out[(opponent, side)] = [base + stride * (k + i) for i in range(games_per_side)]
            k += games_per_side
    return out


def fresh_matches(runs: dict, seeds: dict) -> tuple[list, list]:
    """Every run (name -> run directory) against every opponent on the seeds of :func:`fresh_seeds`:
    the matches ``(blue spec, purple spec, seed)`` for :func:`~baselines.tournament.play_games`
    and the names of their teams ``(blue, purple)``."""
    matches, names = [], []
    for name, spec in runs.items():
        for (opponent, side), side_seeds in seeds.items():
            for seed in side_seeds:
                if side == "blue":
                    matches.append((spec, opponent, seed))
                    names.append((name, opponent))
                else:
                    matches.append((opponent, spec, seed))
                    names.append((opponent, name))
    return matches, names


def study_seeds(settings: dict) -> dict:
    """The integer game seeds the soccer study's games started from, ``{what: [first, last]}``
    (its ``settings``, as ``soccer_study.json`` records them): its tournament, the other variants'
    games, the broken-teammate round, the training-time evaluations and the training copies' first
    resets. Not the demonstrations': they drew 120 reset seeds a run from ``[0, 2**31)`` with a
    generator that also draws once per step, so only replaying them (under the MuJoCo they were
    played with) would tell them; 360 of them meet the fresh seeds and their random-team streams
    (600 numbers) with a chance of about 1 in 10,000."""
    teams = len(settings["learners"]) * len(settings["seeds"]) * len(settings["tournament_variants"]) + 2
    g = settings["games_per_side"]
    top = max(settings["seeds"])
    return {"tournament": [0, teams * (teams - 1) * g - 1],  # schedule(seed=0): k = 0, 1, ... over pairs and sides
            "other variants": [10_000, 10_000 + g - 1],  # soccer_study.main: matches_against(..., 10_000, ...)
            "broken teammate": [20_000, 20_000 + settings["broken_games_per_side"] - 1],  # matches_against(..., 20_000)
            "training-time evaluations": [10_000, 10_000 + top],  # the driver: env.reset(run seed + 10_000)
            "training copies": [0, top + 2 * 7]}  # venv.seed(run seed): copy c resets with run seed + 2c, 8 copies


def overlap(seeds: dict, used: dict) -> list[int]:
    """The numbers that the fresh games' seeds and their random-team streams (``seed … seed + 2``)
    share with the study's games' (:func:`study_seeds`), streams included."""
    fresh = {s + k for side_seeds in seeds.values() for s in side_seeds for k in range(3)}
    old = {s + k for lo, hi in used.values() for s in range(lo, hi + 1) for k in range(3)}
    return sorted(fresh & old)


def record_of(games, team: str, opponent: str) -> dict:
    """``team``'s record against ``opponent`` over ``games`` (both sides): wins, draws, losses,
    the win rate over decided games and over all games, each with its Wilson 95% interval
    (``None`` and ``[0, 1]`` where no game counts)."""
    from baselines.tournament import Record, tally

    r = tally(games).get((team, opponent), Record(team, opponent))
    return {"wins": r.wins, "draws": r.draws, "losses": r.losses, "games": r.games,
            "win_rate": r.win_rate, "win_rate_ci": list(r.win_rate_ci),
            "win_share": r.wins / r.games if r.games else None, "win_share_ci": list(r.share_ci("wins")),
            "goals_for": r.goals_for, "goals_against": r.goals_against}


def pooled(records: list[dict]) -> dict:
    """The records added up, with their rates and Wilson intervals."""
    from baselines.tournament import wilson

    w, d, l = (sum(r[k] for r in records) for k in ("wins", "draws", "losses"))
    n = w + d + l
    return {"wins": w, "draws": d, "losses": l, "games": n,
            "win_rate": w / (w + l) if w + l else None, "win_rate_ci": list(wilson(w, w + l)),
            "win_share": w / n if n else None, "win_share_ci": list(wilson(w, n)),
            "goals_for": sum(r["goals_for"] for r in records), "goals_against": sum(r["goals_against"] for r in records)}


def spread(values) -> dict | None:
    """Min, median and max of the values that exist (``None``: a run with no decided game is left
    out, and counted in ``missing``); ``None`` when none exists."""
    values = list(values)
    present = [v for v in values if v is not None]
    if not present:
        return None
    return {"min": min(present), "median": statistics.median(present), "max": max(present),
            "n": len(present), "missing": len(values) - len(present)}


def verdict(wins: int, decided: int, threshold: float = THRESHOLD) -> dict:
    """The claim "win rate over decided games ≥ ``threshold``" on ``wins`` of ``decided`` games:
    ``met`` if the Wilson 95% interval's low end is ≥ ``threshold``, ``not met`` if its high end
    is below it, else ``undecided`` (no decided game: undecided)."""
    from baselines.tournament import wilson

    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold must be in (0, 1), got {threshold}")
    lo, hi = wilson(wins, decided)
    outcome = "met" if lo >= threshold else "not met" if hi < threshold else "undecided"
    return {"wins": wins, "decided": decided, "win_rate": wins / decided if decided else None,
            "win_rate_ci": [lo, hi], "threshold": threshold, "verdict": outcome}


def best_on_fresh(runs: dict, names) -> list[str]:
    """The runs among ``names`` with the highest win rate over decided games against the scripted
    team on the fresh games (all of them where several tie; runs without a decided game left out)."""
    rated = {n: runs[n]["vs_scripted"]["win_rate"] for n in names if runs[n]["vs_scripted"]["win_rate"] is not None}
    if not rated:
        return []
    top = max(rated.values())
    return [n for n in names if rated.get(n) == top]


def versions() -> dict:
    """The versions the games depend on."""
    import importlib.metadata as metadata

    out = {}
    for package in ("mujoco", "torch", "numpy", "pz_faultyrobots", "stable_baselines3"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = None
    return out


# -- the whole rescoring ----------------------------------------------------------------------------
def rescore(args) -> dict:
    from baselines.tournament import check_env, env_options, play_games

    variant = args.variant
    runs = {}
    for learner in args.learners:
        for seed in args.seeds:
            name = run_name(learner, variant, seed)
            path = os.path.join(args.archive, name)
            if not os.path.exists(os.path.join(path, "checkpoints", "final.zip")):
                raise ValueError(f"--archive {args.archive}: {name} has no checkpoints/final.zip")
            runs[name] = {"learner": learner, "seed": seed, "run_dir": path}
    # the selection, before any game is played
    for name, run in runs.items():
        run["selection"] = selection_score(read_evaluations(os.path.join(run["run_dir"], "evaluations.csv")), args.last)
    selected = {learner: select({n: r["selection"] for n, r in runs.items() if r["learner"] == learner})
                for learner in args.learners}
    overall = select({n: r["selection"] for n, r in runs.items()})
    print(f"selected before the games: {selected}; overall {overall}", flush=True)

    if os.path.exists(args.study_result):
        with open(args.study_result) as f:
            study_record = json.load(f)
        settings = study_record["data"]["settings"]
        study = {"mujoco": study_record["machine"].get("mujoco"), "date": study_record["date"],
                 "games_per_side": settings["games_per_side"],
                 "records": {n: {f"vs_{o}": study_record["data"]["runs"][n][f"vs_{o}"] for o in OPPONENTS}
                             for n in runs if n in study_record["data"]["runs"]}}
    else:
        raise ValueError(f"--study-result {args.study_result!r}: the study's result is needed (its game seeds are refused)")
    used = study_seeds(settings)
    seeds = fresh_seeds(args.games_per_side, args.seed_base)
    shared = overlap(seeds, used)
    if shared:
        raise ValueError(f"--seed-base {args.seed_base}: the fresh games would start from the study's seeds "
                         f"{shared[:5]}{' ...' if len(shared) > 5 else ''}; choose a base above {max(hi for _, hi in used.values()) + 2}")

    env = env_options([r["run_dir"] for r in runs.values()] + list(OPPONENTS), MAX_CYCLES)
    check_env(env)
    start = time.time()
    games = []
    for name, run in runs.items():
        t = time.time()
        matches, names = fresh_matches({name: run["run_dir"]}, seeds)
        played = play_games(matches, env)
        games += [dataclasses.replace(g, blue=b, purple=p) for g, (b, p) in zip(played, names)]
        run.update({f"vs_{o}": record_of(games, name, o) for o in OPPONENTS})
        print(f"{name}: " + ", ".join(f"vs {o} {run[f'vs_{o}']['wins']}-{run[f'vs_{o}']['draws']}-"
                                      f"{run[f'vs_{o}']['losses']}" for o in OPPONENTS)
              + f" ({time.time() - t:.0f} s)", flush=True)
    wall = time.time() - start

    learners = {}
    for learner in args.learners:
        mine = [r for r in runs.values() if r["learner"] == learner]
        learners[learner] = {"runs": [n for n, r in runs.items() if r["learner"] == learner],
                             "selected": selected[learner],
                             "best_on_fresh": best_on_fresh(runs, [n for n, r in runs.items() if r["learner"] == learner])}
        for o in OPPONENTS:
            learners[learner][f"vs_{o}"] = {
                "pooled": pooled([r[f"vs_{o}"] for r in mine]),
                "win_rate_spread": spread(r[f"vs_{o}"]["win_rate"] for r in mine),
                "win_share_spread": spread(r[f"vs_{o}"]["win_share"] for r in mine)}
    best = runs[overall]["vs_scripted"]
    best_learner = learners[runs[overall]["learner"]]["vs_scripted"]["pooled"]
    return {
        "settings": {"archive": args.archive, "variant": variant, "learners": list(args.learners),
                     "seeds": list(args.seeds), "opponents": list(OPPONENTS), "games_per_side": args.games_per_side,
                     "seed_base": args.seed_base, "seed_stride": SEED_STRIDE,
                     "seed_range": [min(min(s) for s in seeds.values()), max(max(s) for s in seeds.values())],
                     "study_seeds": used, "last": args.last, "evaluation_opponent": "random", "max_cycles": MAX_CYCLES, "env": env,
                     "threshold": THRESHOLD, "processes": 1},
        "versions": versions(), "games": len(games), "games_wall_s": wall,
        "runs": runs, "learners": learners,
        "selection": {"per_learner": selected, "overall": overall},
        "verdict": {"run": overall, **verdict(best["wins"], best["wins"] + best["losses"]),
                    "best_on_fresh": best_on_fresh(runs, list(runs)),
                    "learner_pooled": {"learner": runs[overall]["learner"],
                                       **verdict(best_learner["wins"], best_learner["wins"] + best_learner["losses"])}},
        "study": study,
    }


# -- the page -----------------------------------------------------------------------------------------
def _rate(rate, ci) -> str:
    return "–" if rate is None else f"{rate:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def _wdl(r: dict) -> str:
    return f"{r['wins']}–{r['draws']}–{r['losses']}"


def _spread(s: dict | None) -> str:
    if s is None:
        return "–"
    text = f"{s['min']:.2f} / {s['median']:.2f} / {s['max']:.2f}"
    return text + (f" ({s['missing']} run(s) without a decided game)" if s["missing"] else "")


def _study_wdl(r: dict | None) -> str:
    return "–" if r is None else f"{r['won']}–{r['drawn']}–{r['lost']}"


def version_lines(result: dict, installed: str | None) -> list[str]:
    """The MuJoCo the games were played under and, where the MuJoCo installed now (``installed``)
    is another, a line saying so."""
    played = result["data"]["versions"]["mujoco"]
    v = result["data"]["versions"]
    lines = [f"Every game on this page was played under MuJoCo {played} (torch {v['torch']}, numpy {v['numpy']}, "
             f"pz_faultyrobots {v['pz_faultyrobots']})."]
    if installed != played:
        now = "no MuJoCo installed" if installed is None else f"MuJoCo {installed} installed"
        lines.append(f"**Rendered with {now}: these records were played under another version (MuJoCo {played}); "
                     "MuJoCo's minor versions give other games (issue 33), so playing them again here would give "
                     "other records.**")
    return lines


def render_text(result: dict, installed: str | None) -> str:
    """The page, from a result of :func:`rescore` and the MuJoCo version installed now."""
    data = result["data"]
    s, runs, learners = data["settings"], data["runs"], data["learners"]
    per_learner, overall = data["selection"]["per_learner"], data["selection"]["overall"]
    lo, hi = s["seed_range"]
    out = ["# Soccer twos: report 002's runs scored again on fresh game seeds", "",
           f"Written by `benchmarks/soccer_rescore.py` from `benchmarks/results/soccer_rescore.json` (measured "
           f"{result['date'][:10]}, `{result['command']}`, on {result['machine'].get('cpu', 'this machine')}: "
           f"{data['games']} games in {data['games_wall_s'] / 60:.1f} min, {s['processes']} process).", ""]
    out += [line for v in version_lines(result, installed) for line in (v, "")]
    study_seeds_ = ", ".join(f"{what} {a:,}–{b:,}" for what, (a, b) in s["study_seeds"].items())
    out += [f"Every run of the `{s['variant']}` variant (seeds {', '.join(map(str, s['seeds']))} of each learner, "
            f"from `{s['archive']}`) played the scripted and the random team {s['games_per_side']} games on each side, "
            f"{2 * s['games_per_side']} a pairing, on the same game seeds for every run ({lo:,}–{hi:,} in steps of "
            f"{s['seed_stride']}; the study's games started from seeds {study_seeds_}, and its demonstrations from "
            f"random 31-bit seeds). First goal wins, {s['max_cycles']} steps at most. Intervals are Wilson 95% intervals.",
            "",
            "## The best runs, chosen on the training-time evaluations", "",
            f"Chosen before any fresh game, from each run's `evaluations.csv` only: its wins over the games of its "
            f"last {s['last']} evaluations (condition `current`; one row per env step, the later of two), each "
            f"a set of deterministic games of the run's team as blue against the **{s['evaluation_opponent']}** team (the evaluations "
            "never played the scripted team: the selection for the claim against it is on a proxy). Ties: the wins "
            "over all of the run's evaluations, then learner and seed order.", "",
            f"| run | env steps of the last {s['last']} evaluations | wins / games | all evaluations | chosen |",
            "|---|---|---:|---:|---|"]
    for name, r in runs.items():
        sel = r["selection"]
        mark = ", ".join(m for m, chosen in ((f"best {NAMES[r['learner']]}", name == per_learner[r["learner"]]),
                                             ("best overall", name == overall)) if chosen)
        out.append(f"| {name} | {', '.join(f'{x:,}' for x in sel['env_steps'])} | {sel['wins']} / {sel['games']} "
                   f"({sel['score']:.2f}) | {sel['all_wins']} / {sel['all_games']} ({sel['all_score']:.2f}) | {mark} |")
    out += ["", "## Every run on the fresh games", "",
            "| run | vs scripted W–D–L | win rate over decided | wins over all games | vs random W–D–L "
            "| win rate over decided | wins over all games |", "|---|---:|---:|---:|---:|---:|---:|"]
    for name, r in runs.items():
        cells = []
        for o in s["opponents"]:
            rec = r[f"vs_{o}"]
            cells += [_wdl(rec), _rate(rec["win_rate"], rec["win_rate_ci"]), _rate(rec["win_share"], rec["win_share_ci"])]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    study = data.get("study")
    if study:
        out += ["", f"The study's own records of these runs ({2 * study['games_per_side']} games a pairing on its "
                f"tournament's seeds, played under MuJoCo {study['mujoco']}, {study['date'][:10]}), beside the fresh ones:", "",
                "| run | study vs scripted | fresh vs scripted | study vs random | fresh vs random |",
                "|---|---:|---:|---:|---:|"]
        for name, r in runs.items():
            old = study["records"].get(name, {})
            out.append(f"| {name} | {_study_wdl(old.get('vs_scripted'))} | {_wdl(r['vs_scripted'])} | "
                       f"{_study_wdl(old.get('vs_random'))} | {_wdl(r['vs_random'])} |")
    out += ["", "## Per learner: the spread over training seeds, and the pooled record", "",
            "Min / median / max over the learner's seeds of each run's rate; pooled: the seeds' games together.", "",
            "| learner | opponent | win rate over decided (min / median / max) | wins over all games (min / median / max) "
            "| pooled W–D–L | pooled win rate over decided | pooled wins over all games |",
            "|---|---|---:|---:|---:|---:|---:|"]
    for learner, v in learners.items():
        for o in s["opponents"]:
            rec = v[f"vs_{o}"]
            p = rec["pooled"]
            out.append(f"| {NAMES[learner]} | {o} | {_spread(rec['win_rate_spread'])} | {_spread(rec['win_share_spread'])} "
                       f"| {_wdl(p)} | {_rate(p['win_rate'], p['win_rate_ci'])} | {_rate(p['win_share'], p['win_share_ci'])} |")
    verdict_ = data["verdict"]
    pooled_ = verdict_["learner_pooled"]
    threshold = verdict_["threshold"]
    fresh_best = verdict_["best_on_fresh"]
    out += ["", "## Verdict", "",
            f"Claim: the best run wins ≥ {threshold:.2f} of its decided games against the scripted team "
            f"(met if the interval's low end is ≥ {threshold:.2f}, not met if its high end is below it, else undecided). "
            f"The run chosen on the training-time evaluations, {verdict_['run']}, wins "
            f"{verdict_['wins']} of {verdict_['decided']} decided fresh games: "
            f"{_rate(verdict_['win_rate'], verdict_['win_rate_ci'])} — **{verdict_['verdict']}**.", "",
            f"Its learner's {len(learners[pooled_['learner']]['runs'])} seeds pooled ({NAMES[pooled_['learner']]}): "
            f"{pooled_['wins']} of {pooled_['decided']} decided, {_rate(pooled_['win_rate'], pooled_['win_rate_ci'])} — "
            f"{pooled_['verdict']}.", ""]
    top = ", ".join(fresh_best) if fresh_best else "none (no decided game)"
    out.append(f"Best on the fresh games against the scripted team: {top} "
               + ("— the selection matches." if overall in fresh_best else f"— the selection ({overall}) does not match.")
               + "")
    out += [""] + [f"- {NAMES[l]}: chosen {v['selected']}; best on the fresh games {', '.join(v['best_on_fresh']) or 'none'}"
                   f" — {'matches' if v['selected'] in v['best_on_fresh'] else 'does not match'}."
                   for l, v in learners.items()]
    return "\n".join(out) + "\n"


def installed_mujoco() -> str | None:
    import importlib.metadata as metadata

    try:
        return metadata.version("mujoco")
    except metadata.PackageNotFoundError:
        return None


def render(result: dict, doc: str) -> None:
    os.makedirs(os.path.dirname(doc) or ".", exist_ok=True)
    with open(doc, "w") as f:
        f.write(render_text(result, installed_mujoco()))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--archive", default="benchmarks/archives/soccer_study", help="the study's runs")
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=LEARNERS)
    parser.add_argument("--seeds", nargs="+", type=int, default=list(RUN_SEEDS))
    parser.add_argument("--variant", default=TOURNAMENT_VARIANTS[0], choices=TOURNAMENT_VARIANTS)
    parser.add_argument("--games-per-side", type=int, default=GAMES_PER_SIDE)
    parser.add_argument("--seed-base", type=int, default=SEED_BASE)
    parser.add_argument("--last", type=int, default=LAST, help="evaluations the selection pools")
    parser.add_argument("--study-result", default="benchmarks/results/soccer_study.json",
                        help="the study's result: its records beside the fresh ones, its seeds refused")
    parser.add_argument("--render", action="store_true", help="render the existing result file only")
    parser.add_argument("--results-dir", default=None)
    parser.add_argument("--doc", default="docs/results/soccer_rescore.md")
    args = parser.parse_args(argv)
    from results import RESULTS_DIR, write_result

    path = os.path.join(args.results_dir or RESULTS_DIR, "soccer_rescore.json")
    if not args.render:
        import torch

        torch.set_num_threads(1)
        path = write_result("soccer_rescore", rescore(args), results_dir=args.results_dir or RESULTS_DIR)
    with open(path) as f:
        render(json.load(f), args.doc)
    print(f"wrote {args.doc}" + ("" if args.render else f" and {path}"))


if __name__ == "__main__":
    import sys

    try:
        main()
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
