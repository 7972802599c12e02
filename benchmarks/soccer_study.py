"""Report 002's soccer study on one laptop: PPO, A2C, MADDPG and MAAC trained by self-play on
soccer twos, then a tournament, and the verdict on the report's ranking.

Report 002 trained PPO, A2C, MADDPG and MAAC by self-play for about 10,000 episodes and ranked
them by win rate (its Table 1: A2C 0.54, MAAC 0.28, PPO 0.12, MADDPG 0.03). Here every learner
trains ``--seeds`` seeds (3) of each tournament variant (:data:`TOURNAMENT_VARIANTS`: ``demos``,
the recipe) and ``--ablation-seeds`` (1) of each other variant, with the package's own commands (``baselines.ppo.train``,
``baselines.a2c.train``, ``train_off_policy``), each for its learner's env-step budget
(:data:`BUDGETS`, meant to fit issue 14's 30 minutes of one core with two runs at once,
``--jobs 2``; estimated from rates measured beside other work: the result records every run's
wall time, and the rendered page states the longest), in one of the :data:`VARIANTS`:

* ``main`` — self-play from scratch, the base every other variant changes one thing of:
  per-role policies (a striker and a goalie network: PPO and A2C with ``--mode independent``;
  MADDPG and MAAC always have one actor per agent), Unity's team rewards, the dense potential-based shaping terms ``ball_to_goal`` (0.05 per metre), ``approach_ball``
  (0.01 per metre) and ``behind_ball`` (0.05 per metre) for both roles, a kickoff curriculum (ball
  10 m towards the opponent goal, back to the centre in 8 stages over the first half of
  training); in every variant, opponent draws are the random team half of the time
  (``random_ratio`` 0.5: easy games that reach goals early);
* ``shared`` — PPO and A2C with one policy for both roles (``--mode shared`` with the agent
  indicator): what per-role policies change;
* ``sparse`` — no dense shaping and no curriculum (the goal rewards alone): what shaping changes;
* ``guard`` (on request) — the goalie's shaping is ``guard_goal`` (its approach to the scripted
  keeper's guard point, 0.05 per metre) and ``ball_to_goal`` instead of the attacking terms:
  per-role shaping for a goalie that stays home;
* ``scripted`` (on request) — opponent draws are also the scripted team a quarter of the time
  (``scripted_ratio`` 0.25): training against the opponent of the second target.
* ``demos`` — training starts from a behaviour clone of the scripted team (``demo_games`` 120,
  :mod:`baselines.common.demonstrations`; PPO's and A2C's value networks also fitted to the
  demonstrations' returns, ``demo_value``; MADDPG's and MAAC's critics trained alone for
  ``demo_critic_steps`` first; every learner keeps the demonstrations in its policies' loss,
  ``demo_bc_weight`` 1): what a warm start from the heuristics changes. Its wall time includes
  the cloning. **The recipe**: the tournament variant by default, because it is the one the
  measurements say works (PPO at 1M env steps, seed 0, 10 seeded games a side: ``main`` 4–16–0 and
  1–12–7 against the random and the scripted team, seed 1 2–15–3 and 0–12–8; ``demos`` 12–8–0 and
  4–10–6), and the one issue 14's targets are measured on.

Then each tournament variant's runs, the scripted team and the random team meet in a tournament
of their own (:func:`baselines.tournament.run_tournament`: ``--games`` seeded games per pair and
side, first goal wins, 400 steps at most; a video of each first game between first-seed runs and
built-in teams), and every other variant's run plays the random and the scripted team. Last, the
broken-teammate round: every tournament run, and the scripted team as the reference, plays both
built-in teams (``--broken-games`` a side) with its own striker's, then its goalie's drive dead
(``--broken``): how each learner's team copes with a broken teammate.

The study resumes across sittings. A finished run (``runs/soccer_study/<learner>__<variant>__s<seed>``
with its ``study.json``: the configuration it was trained with and its training wall time) is
reused while its configuration is this invocation's. Every run checkpoints :data:`CHECKPOINTS`
times, and a killed one continues from its newest checkpoint (the killed attempt is kept as
``<run>.part<k>``; off-policy learners checkpoint without their replay buffer, which the
continuation refills with random steps, as ``--no-save-buffer``); its wall time is the sum of
its attempts' up to the checkpoints they were continued from (the work kept). ``--archive``
(``benchmarks/archives/soccer_study``) carries finished runs to a fresh machine: every finished
run's small files and a policy-only export of its final checkpoint
(:func:`baselines.pretrained.export`) are written there as it finishes, one directory a run that
is itself a run directory, and runs missing from ``--out`` are copied back from it first (the
archive holds real directories of regular files only: a symlink, device or fifo in it, on reading
or on writing, is refused in one line naming it, as is a run record with a bad value).
Writes ``benchmarks/results/soccer_study.json`` and renders it into
``docs/results/soccer_tournament.md`` (``--render`` renders an existing result only).

Usage: ``python benchmarks/soccer_study.py [--learners ppo a2c maddpg maac] [--variants main demos shared sparse guard scripted]
[--seeds 0 1 2] [--ablation-seeds 0] [--tournament-variants demos] [--broken striker goalie] [--jobs 2] [--games 10]
[--archive DIR] [--render]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import shutil


LEARNERS = ("ppo", "a2c", "maddpg", "maac")
VARIANTS = ("main", "demos", "shared", "sparse")
#: variants run only when named (``--variants``): what each changes from ``main``
EXTRA_VARIANTS = ("guard", "scripted")
#: variants whose runs (``--seeds`` each) meet in a tournament of their own with the built-in teams;
#: the others' runs (``--ablation-seeds`` each) play the built-in teams only
TOURNAMENT_VARIANTS = ("demos",)
#: the roles whose drive dies in the broken-teammate round (``--broken``)
BROKEN = ("striker", "goalie")
ABLATIONS = {"shared": "one shared policy instead of per-role policies",
             "sparse": "no dense shaping and no curriculum",
             "guard": "the goalie shaped to guard its goal (guard_goal) instead of attacking",
             "scripted": "the scripted team drawn as the opponent a quarter of the time",
             "demos": "a warm start from a behaviour clone of the scripted team"}
#: env steps per run, meant to fit 30 minutes of one core with two runs at once (measured two at
#: once, ``main``: PPO's 1M took 1,445 and 1,514 s, A2C's 900k 1,351 s (1.2M would take ~40
#: minutes), MADDPG's 300k 1,407 s; with demonstrations beside three others MAAC ran 194 env steps/s)
BUDGETS = {"ppo": 1_000_000, "a2c": 900_000, "maddpg": 300_000, "maac": 300_000}
#: report 002's Table 1 (win rates by self-play)
REPORT_002 = {"a2c": 0.54, "maac": 0.28, "ppo": 0.12, "maddpg": 0.03}
NAMES = {"ppo": "PPO", "a2c": "A2C", "maddpg": "MADDPG", "maac": "MAAC"}

MAX_CYCLES = 400  # training episodes and tournament games (first goal wins)
DENSE = {"shaping": ["ball_to_goal", "approach_ball", "behind_ball"], "shaping_roles": ["striker", "goalie"],
         "shaping_weights": {"ball_to_goal": 0.05, "approach_ball": 0.01, "behind_ball": 0.05}}
#: the ``guard`` variant's weights: the striker's attacking terms, the goalie's guard point
GUARD = {"shaping": ["ball_to_goal", "approach_ball", "behind_ball", "guard_goal"],
         "shaping_roles": ["striker", "goalie"],
         "shaping_weights": {"ball_to_goal": 0.05, "approach_ball": {"striker": 0.01},
                             "behind_ball": {"striker": 0.05}, "guard_goal": {"goalie": 0.05}}}
#: opponent draws that are the random team (``SelfPlayConfig.random_ratio``), every variant
RANDOM_RATIO = 0.5
#: the ``scripted`` variant's draws of the scripted team (``SelfPlayConfig.scripted_ratio``)
SCRIPTED_RATIO = 0.25
#: the ``demos`` variant's games of the scripted team to clone (``SelfPlayConfig.demo_games``)
DEMO_GAMES = 120
#: checkpoints a run writes (every ``steps // CHECKPOINTS`` env steps): where a killed run continues
CHECKPOINTS = 10
#: a finished run's record: the configuration it trained with and its wall time over attempts
STUDY_FILE = "study.json"
#: the files of a finished run that ``--archive`` keeps (beside its policy-only final checkpoint)
ARCHIVED_FILES = (STUDY_FILE, "config.json", "summary.txt", "evaluations.csv")


def env_kwargs(variant: str) -> dict:
    kwargs = {"obs_type": "vector", "reward_mode": "team", "max_cycles": MAX_CYCLES}
    if variant != "sparse":
        kwargs.update(GUARD if variant == "guard" else DENSE)
    return kwargs


def configs(learner: str, variant: str, seed: int, args):
    """(learner config, EnvConfig, RunConfig, SelfPlayConfig) of one run."""
    from baselines import a2c, maac, maddpg, ppo
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.selfplay import SelfPlayConfig

    steps = args.steps or BUDGETS[learner]
    on_policy = learner in ("ppo", "a2c")
    n_envs = 8 if on_policy else 4
    if learner == "ppo":  # shorter rollouts than SB3's 2048: more updates in a CPU budget
        config = ppo.PPOConfig(n_steps=128, batch_size=512, n_epochs=5, ent_coef=0.005, net_arch="128,128")
    elif learner == "a2c":
        config = a2c.A2CConfig(ent_coef=0.005, net_arch="128,128")
    elif learner == "maddpg":
        config = maddpg.MADDPGConfig(batch_size=256, buffer_size=200_000, hidden="128,128")
    else:
        config = maac.MAACConfig(buffer_size=200_000)
    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs=env_kwargs(variant), n_envs=n_envs,
                    agent_indicator=on_policy)
    mode = "independent" if on_policy and variant != "shared" else "shared"
    run = RunConfig(total_timesteps=steps, mode=mode, seed=seed, runs_dir=args.out, progress=False,
                    run_name=run_name(learner, variant, seed), eval_every=steps // args.evals if args.evals else 0,
                    eval_episodes=args.eval_episodes, checkpoint_every=max(1, steps // CHECKPOINTS),
                    save_buffer=on_policy)
    curriculum = {} if variant == "sparse" else {"curriculum_advance": 10.0, "curriculum_steps": steps // 2}
    selfplay = SelfPlayConfig(self_play=True, save_steps=20_000, swap_steps=5_000, window=10,
                              random_ratio=RANDOM_RATIO, scripted_ratio=SCRIPTED_RATIO if variant == "scripted" else 0.0,
                              demo_games=DEMO_GAMES if variant == "demos" else 0,
                              demo_value=variant == "demos" and on_policy, **curriculum)
    return config, env, run, selfplay


def run_name(learner: str, variant: str, seed: int) -> str:
    return f"{learner}__{variant}__s{seed}"


def applies(learner: str, variant: str) -> bool:
    """Per-role vs shared is a choice only SB3's learners have (the others have per-agent actors)."""
    return variant != "shared" or learner in ("ppo", "a2c")


def expected_configs(learner: str, variant: str, seed: int, args) -> dict:
    """The configuration a run of the study trains with, as its ``study.json`` records it (where
    its directory lies, ``runs_dir``, left out: archived runs move)."""
    saved = {type(c).__name__: dataclasses.asdict(c) for c in configs(learner, variant, seed, args)}
    saved["RunConfig"].pop("runs_dir")
    return saved


def _with_defaults(saved: dict, expected: dict) -> dict:
    """``saved`` configs with the options it does not name at their defaults: an option added to
    the package after a run trained (its default keeps the earlier behaviour) does not make the
    run a different configuration."""
    from baselines import a2c, maac, maddpg, ppo
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.selfplay import SelfPlayConfig

    classes = {c.__name__: c for c in (EnvConfig, RunConfig, SelfPlayConfig, ppo.PPOConfig, a2c.A2CConfig,
                                       maddpg.MADDPGConfig, maac.MAACConfig)}
    out = {}
    for name, values in saved.items():
        if name in classes and name in expected and isinstance(values, dict):
            defaults = dataclasses.asdict(classes[name]())
            values = {**{k: v for k, v in defaults.items() if k in expected[name]}, **values}
        out[name] = values
    return out


#: run options a continued attempt sets afresh (the steps left, the checkpoint it resumes)
_PER_ATTEMPT = ("total_timesteps", "resume")


def _same_start(saved: dict, expected: dict) -> bool:
    """Whether a killed attempt's saved configuration is the one this study would train (its
    steps and resume path aside: a continued attempt has its own)."""
    def strip(configs):
        run = {k: v for k, v in configs.get("RunConfig", {}).items() if k not in _PER_ATTEMPT + ("runs_dir",)}
        return {**configs, "RunConfig": run}
    saved = _with_defaults(saved, expected)
    return all(strip(saved).get(k) == v for k, v in strip(expected).items())


def _parts(run_dir: str) -> list[str]:
    k, parts = 1, []
    while os.path.isdir(f"{run_dir}.part{k}"):
        parts.append(f"{run_dir}.part{k}")
        k += 1
    return parts


def _remove(run_dir: str) -> None:
    for path in [run_dir] + _parts(run_dir):
        shutil.rmtree(path, ignore_errors=True)


def finished(learner: str, variant: str, seed: int, args) -> str | None:
    """The run's directory if it finished with this study's configuration, else None. A
    differently configured directory is removed with its killed attempts; a killed attempt of
    this configuration is left for :func:`train_one` to continue."""
    run_dir = os.path.join(args.out, run_name(learner, variant, seed))
    if not os.path.isdir(run_dir):
        return None
    expected = expected_configs(learner, variant, seed, args)
    try:
        with open(os.path.join(run_dir, STUDY_FILE)) as f:
            record = json.load(f)
    except (OSError, ValueError):
        record = None
    if record is not None:
        if _with_defaults(record.get("configs", {}), expected) == expected and os.path.exists(os.path.join(run_dir, "checkpoints", "final.zip")):
            return run_dir
        _remove(run_dir)
        return None
    try:
        with open(os.path.join(run_dir, "config.json")) as f:
            saved = json.load(f)
    except (OSError, ValueError):
        saved = {}
    if not _same_start(saved, expected):
        _remove(run_dir)
    return None


def _kept_seconds(part: str) -> float:
    """The training time of a killed attempt that its continuation kept: from its start (its
    ``config.json``) to its newest checkpoint."""
    from baselines.common.checkpoint import newest_checkpoint

    newest = newest_checkpoint(part)
    return os.path.getmtime(newest[0]) - os.path.getmtime(os.path.join(part, "config.json")) if newest else 0.0


def train_one(learner: str, variant: str, seed: int, args) -> tuple[str, float]:
    """Train one run (continuing a killed attempt from its newest checkpoint) and write its
    ``study.json``; the run directory and its training wall time over attempts."""
    import importlib

    from baselines.common.checkpoint import newest_checkpoint
    from baselines.common.off_runner import train_off_policy
    from baselines.common.run import write_json

    expected = expected_configs(learner, variant, seed, args)
    config, env, run, selfplay = configs(learner, variant, seed, args)
    path = os.path.join(args.out, run.run_name)
    if os.path.isdir(path):  # a killed attempt (finished() removed any other kind): keep it aside
        os.rename(path, f"{path}.part{len(_parts(path)) + 1}")
    parts = _parts(path)
    for part in parts:
        if not newest_checkpoint(part):
            shutil.rmtree(part)  # it never saved: nothing of it is kept
    parts = [p for p in parts if os.path.isdir(p)]
    newest = max((c for c in map(newest_checkpoint, parts) if c), key=lambda c: c[1], default=None)
    if newest is not None:
        run = dataclasses.replace(run, resume=newest[0], total_timesteps=max(1, run.total_timesteps - newest[1]))
    if learner in ("ppo", "a2c"):
        run_dir = importlib.import_module(f"baselines.{learner}").train(config, env, run, selfplay)
    else:
        run_dir = train_off_policy(learner, importlib.import_module(f"baselines.{learner}"), config, env, run,
                                   selfplay=selfplay)
    with open(os.path.join(run_dir, "summary.txt")) as f:
        text = f.read()
    wall = float(re.search(r"wall time: ([\d.]+) s", text).group(1))  # this attempt's training
    demos = re.search(r"^demonstrations: .*took ([\d.]+) s", text, re.M)  # the warm start, before it
    wall += sum(_kept_seconds(p) for p in parts) + (float(demos.group(1)) if demos else 0.0)
    write_json(os.path.join(run_dir, STUDY_FILE), {"configs": expected, "wall_s": wall,
                                                    "attempts": [os.path.basename(p) for p in parts],
                                                    "continued_from": newest[0] if newest else None})
    return run_dir, wall


#: a run's directory name (:func:`run_name`)
RUN_NAME = re.compile(r"[a-z0-9]+__[a-z]+__s\d+")
#: what an archived run must hold: its record and the files the study reads back from it
ARCHIVED_REQUIRED = (STUDY_FILE, "config.json", "summary.txt", "checkpoints/final.zip")


def _archive_entry(archive: str, name: str) -> str:
    """``<archive>/<name>``, refused in one line if it exists as anything but a real directory
    (a symlink is never written through)."""
    import stat

    from baselines.common.run import file_kind

    path = os.path.join(archive, name)
    if os.path.lexists(path):
        mode = os.lstat(path).st_mode
        if not stat.S_ISDIR(mode):
            raise ValueError(f"--archive {archive}: {name} is {file_kind(mode)}; an archive holds real directories "
                             "of regular files only")
    return path


def archive_run(run_dir: str, archive: str) -> str:
    """Copy a finished run's :data:`ARCHIVED_FILES` and a policy-only export of its final
    checkpoint into ``<archive>/<run>`` (itself a run directory the tournament reads). Regular
    files only: a symlinked or special file of the run, or a symlink where the copy goes, is
    refused in one line naming it, before the archive is touched."""
    from baselines.common.run import check_regular
    from baselines.pretrained import export

    name = os.path.basename(os.path.normpath(run_dir))
    target, tmp = _archive_entry(archive, name), _archive_entry(archive, name + ".tmp")
    sources = [n for n in ARCHIVED_FILES if os.path.lexists(os.path.join(run_dir, n))]
    for source in sources + ["checkpoints/final.zip"]:
        check_regular(os.path.join(run_dir, source), run_dir)
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(os.path.join(tmp, "checkpoints"))
    _copy_files(run_dir, tmp, sources)
    export(os.path.join(run_dir, "checkpoints", "final.zip"), os.path.join(tmp, "checkpoints", "final.zip"))
    shutil.rmtree(target, ignore_errors=True)
    os.replace(tmp, target)
    return target


def _copy_files(src: str, dst: str, names) -> None:
    from baselines.common.run import open_nofollow

    for name in names:
        with open_nofollow(os.path.join(src, name)) as f, open(os.path.join(dst, name), "xb") as out:
            shutil.copyfileobj(f, out)


def _read_nofollow(path: str) -> bytes | None:
    from baselines.common.run import open_nofollow

    try:
        with open_nofollow(path) as f:
            return f.read()
    except (OSError, ValueError):
        return None


def _archived(run_dir: str, archive: str) -> bool:
    """Whether ``archive`` holds this finished run (the same ``study.json``; nothing followed
    through a symlink)."""
    name = os.path.basename(os.path.normpath(run_dir))
    mine = _read_nofollow(os.path.join(run_dir, STUDY_FILE))
    folder = os.path.join(archive, name)
    theirs = None if os.path.islink(folder) else _read_nofollow(os.path.join(folder, STUDY_FILE))
    return mine is not None and mine == theirs


def check_archived_run(source: str) -> None:
    """Refuse in one line an archived run directory ``source`` that holds a symlink (to a file or
    a folder), a device, a fifo or a socket anywhere, that lacks one of :data:`ARCHIVED_REQUIRED`,
    or whose ``study.json`` is not a study record (configs, a wall time >= 0, attempts)."""
    import math

    from baselines.common.run import check_tree

    entries = {rel for rel, is_dir in check_tree(source) if not is_dir}
    for required in ARCHIVED_REQUIRED:
        if required not in entries:
            raise ValueError(f"archived run {source} lacks {required}")
    try:
        with open(os.path.join(source, STUDY_FILE)) as f:
            record = json.load(f)
    except ValueError as error:
        raise ValueError(f"{os.path.join(source, STUDY_FILE)} is not JSON ({error})") from None
    wall = record.get("wall_s") if isinstance(record, dict) else None
    attempts = record.get("attempts", []) if isinstance(record, dict) else None
    if not isinstance(record, dict) or not isinstance(record.get("configs"), dict) \
            or isinstance(wall, bool) or not isinstance(wall, (int, float)) or not math.isfinite(wall) or wall < 0 \
            or not isinstance(attempts, list) \
            or not all(isinstance(a, str) and re.fullmatch(RUN_NAME.pattern + r"\.part\d+", a) for a in attempts) \
            or not isinstance(record.get("continued_from"), (str, type(None))):
        raise ValueError(f"{os.path.join(source, STUDY_FILE)} is not a study record (configs, wall_s >= 0, attempts "
                         "<run>.part<k>, continued_from)")
    try:
        with open(os.path.join(source, "config.json")) as f:
            config = json.load(f)
    except ValueError as error:
        raise ValueError(f"{os.path.join(source, 'config.json')} is not JSON ({error})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{os.path.join(source, 'config.json')} is not a run's configuration (a JSON object)")


def _archive_runs(archive: str) -> list[str]:
    """The names of the finished runs in directory ``archive``, each checked
    (:func:`check_archived_run`) before any is copied: a symlink or special file among them, or
    where a run should be, refuses the archive in one line naming it."""
    import stat

    from baselines.common.run import file_kind

    if not os.path.isdir(archive):
        return []
    names = []
    for name in sorted(os.listdir(archive)):
        source = os.path.join(archive, name)
        mode = os.lstat(source).st_mode
        if stat.S_ISREG(mode):
            continue  # a plain file is not a run
        if not stat.S_ISDIR(mode):
            raise ValueError(f"--archive {archive}: {name} is {file_kind(mode)}; an archive holds real directories "
                             "of regular files only")
        if name.endswith(".tmp") or not os.path.lexists(os.path.join(source, STUDY_FILE)):
            continue  # an unfinished copy: nothing is read from it
        if not RUN_NAME.fullmatch(name):
            raise ValueError(f"--archive {archive}: {name} is not a run's name (<learner>__<variant>__s<seed>)")
        check_archived_run(source)
        names.append(name)
    return names


def restore_archive(archive: str, out: str) -> int:
    """Copy the archived runs that ``out`` does not hold into it; how many. The whole archive is
    checked first (:func:`_archive_runs`), and the copy never follows a link
    (:func:`~baselines.common.run.copy_tree`)."""
    from baselines.common.run import copy_tree

    count = 0
    for name in _archive_runs(archive):
        target = os.path.join(out, name)
        if os.path.exists(os.path.join(target, STUDY_FILE)):
            continue
        if os.path.islink(target):
            raise ValueError(f"--out {out}: {name} is a symlink; a run is copied into a real directory only")
        _remove(target)
        copy_tree(os.path.join(archive, name), target)
        count += 1
    return count


def summary_of(run_dir: str) -> dict:
    """Wall time, env steps/s, episodes and the final Elo of a finished run."""
    text = open(os.path.join(run_dir, "summary.txt")).read()
    elo = re.search(r"Elo (-?[\d.]+)", text)
    wall = float(re.search(r"wall time: ([\d.]+) s", text).group(1))
    if os.path.exists(os.path.join(run_dir, STUDY_FILE)):  # over every attempt of a continued run
        with open(os.path.join(run_dir, STUDY_FILE)) as f:
            wall = json.load(f)["wall_s"]
    return {"wall_s": wall,
            "env_steps_per_s": float(re.search(r"env steps/s: (\d+)", text).group(1)),
            "episodes": int(re.search(r"episodes: (\d+)", text).group(1)),
            "elo": float(elo.group(1)) if elo else None}


def matches_against(run_dirs: dict, opponents, games: int, seed: int, jobs: int, broken: str | None = None) -> list:
    """Every team in ``run_dirs`` (name -> run directory or built-in team) against each of
    ``opponents``, ``games`` seeded games per side; the played games, named by ``run_dirs``'s keys.
    ``broken``: a role (``striker`` or ``goalie``) whose drive is dead from the kickoff in the
    ``run_dirs`` team, on whichever side it plays (its opponents stay healthy)."""
    import concurrent.futures
    import multiprocessing

    from baselines.tournament import _play_chunk, env_options, play_games

    env = env_options(list(run_dirs.values()), MAX_CYCLES)
    matches, names, faults = [], [], []  # (blue spec, purple spec, seed), (blue name, purple name), faults
    for name, spec in run_dirs.items():
        for opponent in opponents:
            for k in range(games):
                for side, match, pair in (("blue", (spec, opponent, seed + k), (name, opponent)),
                                          ("purple", (opponent, spec, seed + k), (opponent, name))):
                    matches.append(match)
                    names.append(pair)
                    faults.append((f"dead({side}_{broken})",) if broken else ())
    groups = {}  # games with the same faults play on one env: split each group into ``jobs`` chunks
    for k, fault in enumerate(faults):
        groups.setdefault(fault, []).append(k)
    chunks = [(group[j::jobs], fault) for fault, group in groups.items() for j in range(jobs) if group[j::jobs]]
    tasks = [([matches[k] for k in index], env, list(fault) or None) for index, fault in chunks]
    if jobs == 1:
        parts = [play_games(*task) for task in tasks]
    else:
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            parts = list(pool.map(_play_chunk, tasks))
    played = [None] * len(matches)
    for (index, _), part in zip(chunks, parts):
        for k, game in zip(index, part):
            played[k] = dataclasses.replace(game, blue=names[k][0], purple=names[k][1])
    return played


def record(games, team: str, opponent_of) -> dict:
    """Wins, draws, losses of ``team`` over ``games`` against opponents for which ``opponent_of``
    is true, with the win rate over decided games and its Wilson interval."""
    from baselines.tournament import wilson

    w = d = l = 0
    for g in games:
        if g.blue == team and opponent_of(g.purple):
            mine, theirs = g.goals_blue, g.goals_purple
        elif g.purple == team and opponent_of(g.blue):
            mine, theirs = g.goals_purple, g.goals_blue
        else:
            continue
        w, d, l = w + (mine > theirs), d + (mine == theirs), l + (mine < theirs)
    decided = w + l
    return {"won": w, "drawn": d, "lost": l, "win_rate": w / decided if decided else None,
            "win_rate_ci": list(wilson(w, decided))}


def pooled(records: list[dict]) -> dict:
    from baselines.tournament import wilson

    w, d, l = (sum(r[k] for r in records) for k in ("won", "drawn", "lost"))
    return {"won": w, "drawn": d, "lost": l, "win_rate": w / (w + l) if w + l else None,
            "win_rate_ci": list(wilson(w, w + l))}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=LEARNERS)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS + EXTRA_VARIANTS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="seeds of the tournament variants' runs")
    parser.add_argument("--ablation-seeds", nargs="+", type=int, default=[0], help="seeds of the other variants' runs")
    parser.add_argument("--tournament-variants", nargs="*", default=list(TOURNAMENT_VARIANTS),
                        choices=VARIANTS + EXTRA_VARIANTS,
                        help="variants whose runs meet in a tournament of their own (those among --variants)")
    parser.add_argument("--broken", nargs="*", default=list(BROKEN), choices=BROKEN,
                        help="roles whose drive dies in the broken-teammate round (none: no such round)")
    parser.add_argument("--broken-games", type=int, default=5, help="games per side in the broken-teammate round")
    parser.add_argument("--steps", type=int, default=0, help="env steps per run (0: each learner's budget)")
    parser.add_argument("--games", type=int, default=10, help="games per pair and side")
    parser.add_argument("--jobs", type=int, default=2, help="runs (and game processes) at once")
    parser.add_argument("--out", default="runs/soccer_study")
    parser.add_argument("--archive", default="benchmarks/archives/soccer_study",
                        help="directory of finished runs (small files, policy-only final checkpoint): read into "
                             "--out first, added to as runs finish ('' for none)")
    parser.add_argument("--train-only", action="store_true", help="train what is missing, then stop")
    parser.add_argument("--no-video", action="store_true", help="no match videos")
    parser.add_argument("--evals", type=int, default=10, help="evaluations against the random team during a run")
    parser.add_argument("--eval-episodes", type=int, default=10, help="games per evaluation")
    parser.add_argument("--render", action="store_true", help="render the existing result file only")
    parser.add_argument("--results-dir", default=None)
    parser.add_argument("--doc", default="docs/results/soccer_tournament.md")
    args = parser.parse_args(argv)
    from results import RESULTS_DIR, run_all, write_result

    results_dir = args.results_dir or RESULTS_DIR
    if args.render:
        with open(os.path.join(results_dir, "soccer_study.json")) as f:
            render(json.load(f), args.doc)
        print(f"wrote {args.doc}")
        return
    from baselines.common.config import check_output_dir

    check_output_dir("--out", args.out)
    if args.archive:  # a bad archive is refused before anything is made
        check_output_dir("--archive", args.archive)
        _archive_runs(args.archive)
    os.makedirs(args.out, exist_ok=True)
    if args.archive:
        print(f"{restore_archive(args.archive, args.out)} runs copied from {args.archive}", flush=True)
    ranked = [v for v in args.variants if v in args.tournament_variants]
    runs = [(l, v, s) for v in args.variants for l in args.learners
            for s in (args.seeds if v in ranked else args.ablation_seeds) if applies(l, v)]
    done = {}
    for run in runs:
        run_dir = finished(*run, args)
        if run_dir:
            done[run] = run_dir
            print(f"{run_name(*run)}: reusing {run_dir}", flush=True)
            if args.archive and not _archived(run_dir, args.archive):
                archive_run(run_dir, args.archive)

    def trained(task, result):
        run = task[:3]
        done[run], elapsed = result
        print(f"{run_name(*run)}: {elapsed:.0f} s ({done[run]})", flush=True)
        if args.archive:
            archive_run(done[run], args.archive)

    run_all(train_one, [(*r, args) for r in runs if r not in done], args.jobs, trained)
    if args.train_only:
        return
    from baselines.tournament import Game, run_tournament

    summaries, games_of, team_of = {}, {}, {}  # per tournament variant; run name -> tournament team name
    for variant in ranked:
        mine = {run_name(*r): done[r] for r in runs if r[1] == variant}
        out = os.path.join(args.out, f"tournament_{variant}")
        first_seed = {run_name(*r) for r in runs if r[1] == variant and r[2] == min(args.seeds)}
        summary = run_tournament(list(mine.values()) + ["scripted", "random"], args.games, out,
                                 max_cycles=MAX_CYCLES, jobs=args.jobs, video=not args.no_video,
                                 video_teams=sorted(first_seed) + ["scripted", "random"])
        summaries[variant] = summary
        team_of.update(zip(mine, summary["teams"]))
        games_of[variant] = [Game(**row) for row in _read_games(os.path.join(out, "games.csv"))]
    ablations = {run_name(*r): done[r] for r in runs if r[1] not in ranked}
    ablation_games = matches_against(ablations, ["random", "scripted"], args.games, 10_000, args.jobs) if ablations else []
    # the broken-teammate round: every tournament run, and the scripted team as the reference
    ranked_runs = {run_name(*r): done[r] for r in runs if r[1] in ranked}
    broken_games = {role: matches_against({**ranked_runs, "scripted (broken)": "scripted"}, ["random", "scripted"],
                                          args.broken_games, 20_000, args.jobs, broken=role)
                    for role in args.broken}
    per_run = {}
    for r in runs:
        name = run_name(*r)
        team = team_of.get(name, name)
        pool = games_of[r[1]] if r[1] in ranked else ablation_games
        learner = r[0]
        per_run[name] = {
            "learner": learner, "variant": r[1], "seed": r[2], "run_dir": done[r], **summary_of(done[r]),
            "vs_random": record(pool, team, lambda o: o == "random"),
            "vs_scripted": record(pool, team, lambda o: o == "scripted"),
            "vs_learners": record(pool, team, lambda o, lrn=learner: o not in ("random", "scripted")
                                  and not o.startswith(f"{lrn}__")) if r[1] in ranked else None,
            "rating": summaries[r[1]]["ratings"].get(team) if r[1] in ranked else None,
            "broken": {role: {f"vs_{o}": record(g, name, lambda x, o=o: x == o) for o in ("random", "scripted")}
                       for role, g in broken_games.items()} if r[1] in ranked else None,
        }
    learners = {}
    for learner in args.learners:
        for variant in args.variants:
            mine = [v for v in per_run.values() if v["learner"] == learner and v["variant"] == variant]
            if not mine:
                continue
            learners[f"{learner}__{variant}"] = {
                "learner": learner, "variant": variant, "seeds": [v["seed"] for v in mine],
                "vs_random": pooled([v["vs_random"] for v in mine]),
                "vs_scripted": pooled([v["vs_scripted"] for v in mine]),
                "vs_learners": pooled([v["vs_learners"] for v in mine]) if variant in ranked else None,
                "broken": {role: {o: pooled([v["broken"][role][o] for v in mine]) for o in ("vs_random", "vs_scripted")}
                           for role in args.broken} if variant in ranked else None,
                "wall_s_max": max(v["wall_s"] for v in mine), "env_steps": configs(learner, variant, 0, args)[2].total_timesteps,
            }
    scripted_broken = {role: {f"vs_{o}": record(g, "scripted (broken)", lambda x, o=o: x == o)
                              for o in ("random", "scripted")} for role, g in broken_games.items()}
    scripted_healthy = {f"vs_{o}": record(games_of[ranked[0]], "scripted", lambda x, o=o: x == o)
                        for o in ("random", "scripted")} if ranked else None
    data = {"settings": {"learners": args.learners, "variants": args.variants, "seeds": args.seeds,
                         "ablation_seeds": args.ablation_seeds, "tournament_variants": ranked,
                         "broken": args.broken, "broken_games_per_side": args.broken_games,
                         "games_per_side": args.games, "max_cycles": MAX_CYCLES, "jobs": args.jobs,
                         "budgets": {l: args.steps or BUDGETS[l] for l in args.learners},
                         "env_kwargs": {v: env_kwargs(v) for v in args.variants}},
            "runs": per_run, "learners": learners,
            "tournaments": {v: {k: t[k] for k in ("standings", "ratings", "heatmap", "videos")} for v, t in summaries.items()},
            "scripted": {"healthy": scripted_healthy, "broken": scripted_broken},
            "report_002": REPORT_002}
    path = write_result("soccer_study", data, results_dir=results_dir)
    with open(path) as f:
        render(json.load(f), args.doc)
    print(f"wrote {path} and {args.doc}")


def _read_games(path: str):
    import csv

    with open(path) as f:
        for row in csv.DictReader(f):
            yield {"blue": row["blue"], "purple": row["purple"], "seed": int(row["seed"]),
                   "goals_blue": int(row["goals_blue"]), "goals_purple": int(row["goals_purple"]),
                   "steps": int(row["steps"])}


def _rate(rec: dict | None) -> str:
    if rec is None or rec["win_rate"] is None:
        return "–"
    lo, hi = rec["win_rate_ci"]
    return f"{rec['win_rate']:.2f} [{lo:.2f}, {hi:.2f}]"


def _wdl(rec: dict | None) -> str:
    if rec is None or rec["won"] + rec["drawn"] + rec["lost"] == 0:  # no games: not a record of 0–0–0
        return "–"
    return f"{rec['won']}–{rec['drawn']}–{rec['lost']}"


def verdict(learners: dict, ranked=("main",)) -> list[str]:
    """Plain sentences on report 002's ranking and the targets, from the pooled records: for each
    of the ``ranked`` variants (those with a tournament of their own), then what each other variant
    changes from ``main`` (self-play from scratch, the base each of them changes one thing of)."""
    lines = []
    for variant in ranked:
        lines += _ranking(learners, variant)
    main = {v["learner"]: v for v in learners.values() if v["variant"] == "main"}
    best = max(((v["vs_scripted"]["win_rate"] or 0.0, v["learner"]) for v in learners.values()
                if v["variant"] in ranked), default=(0.0, None))
    others = [(v["vs_scripted"]["win_rate"] or 0.0, v["learner"], v["variant"]) for v in learners.values()
              if v["variant"] not in ranked]
    if others and max(others)[0] > best[0]:
        rate, learner, variant = max(others)
        lines.append(f"With {ABLATIONS[variant]}, {NAMES[learner]} wins {rate:.2f} of its decided games against the "
                     f"scripted team ({_rate(learners[f'{learner}__{variant}']['vs_scripted'])}): the 0.50 target is "
                     f"{'met' if rate >= 0.5 else 'not met'} in that variant.")
    changes = []
    for variant, what in ABLATIONS.items():
        for learner, base in main.items():
            other = learners.get(f"{learner}__{variant}")
            if other is None:
                continue
            parts = [f"{opponent} {_compare(base[f'vs_{opponent}'], other[f'vs_{opponent}'])}"
                     for opponent in ("random", "scripted")]
            changes.append(f"{NAMES[learner]} with {what}: against " + "; against ".join(parts) + ".")
    if changes:  # each ablation changes one thing of `main`, against the built-in teams
        lines += ["### What each variant changes from `main`: per-role policies, shaping, the warm start"] + changes
    return lines


def _ranking(learners: dict, variant: str) -> list[str]:
    """The ranking of one tournament variant's learners against report 002's, and its targets."""
    main = {v["learner"]: v for v in learners.values() if v["variant"] == variant}
    if not main:
        return []
    label = "" if variant == "main" else f"With {ABLATIONS.get(variant, variant)} (`{variant}`): "
    short = "" if variant == "main" else f"`{variant}`: "
    order = sorted(main, key=lambda l: -(main[l]["vs_learners"]["win_rate"] or 0.0))
    lines = [f"{label}Ranking by win rate over decided games against the other learners' teams: "
             + " > ".join(NAMES[l] for l in order) + "; report 002: A2C > MAAC > PPO > MADDPG."]
    ranked = sorted(REPORT_002, key=lambda l: -REPORT_002[l])
    for i, a in enumerate(ranked):
        for b in ranked[i + 1:]:
            if a not in main or b not in main:
                continue
            ra, rb = main[a]["vs_learners"], main[b]["vs_learners"]
            if ra["win_rate"] is None or rb["win_rate"] is None:
                lines.append(f"- {NAMES[a]} > {NAMES[b]}: no decided games")
            elif ra["win_rate_ci"][0] > rb["win_rate_ci"][1]:
                lines.append(f"- {NAMES[a]} > {NAMES[b]}: supported (intervals apart)")
            elif rb["win_rate_ci"][0] > ra["win_rate_ci"][1]:
                lines.append(f"- {NAMES[a]} > {NAMES[b]}: contradicted ({NAMES[b]} is ahead, intervals apart)")
            else:
                lines.append(f"- {NAMES[a]} > {NAMES[b]}: not decided (intervals overlap)")
    for learner, v in main.items():
        r = v["vs_random"]
        ok = r["win_rate"] is not None and r["win_rate"] >= 0.9
        lines.append(f"{short}Target ≥ 0.90 of decided games against the random team, {NAMES[learner]}: "
                     f"{_rate(r)} — {'met' if ok else 'not met'}.")
    best = max((v["vs_scripted"]["win_rate"] or 0.0, l) for l, v in main.items())
    lines.append(f"{short}Target ≥ 0.50 against the scripted team for the best learner ({NAMES[best[1]]}, "
                 f"{best[0]:.2f}): {'met' if best[0] >= 0.5 else 'not met'}.")
    return lines


def broken_lines(learners: dict, scripted: dict) -> list[str]:
    """What a dead teammate's drive changes, per learner of the tournament variants and for the
    scripted team, against each built-in opponent."""
    lines = []
    teams = [(f"{NAMES[v['learner']]} (`{v['variant']}`)", v, v["broken"]) for v in learners.values() if v.get("broken")]
    if scripted.get("healthy"):
        teams.append(("The scripted team", scripted["healthy"], scripted["broken"]))
    for label, healthy, broken in teams:
        for role, records in broken.items():
            parts = [f"{o} {_compare(healthy[f'vs_{o}'], records[f'vs_{o}'], 'healthy')}" for o in ("random", "scripted")]
            lines.append(f"{label} with its {role}'s drive dead: against " + "; against ".join(parts) + ".")
    return lines


def _compare(main: dict, other: dict, base: str = "`main`'s") -> str:
    """How the variant's win rate over decided games stands to ``main``'s (``base``); where that
    cannot tell them apart (mostly draws: too few decided games, or overlapping intervals), also
    the share of all games won, which still separates a team that never scores from one that does."""
    rates = f"{_rate(other)} vs {base} {_rate(main)}"
    if main["win_rate"] is None or other["win_rate"] is None:
        share = _won_share(main, other, base)
        return f"{rates} (too few decided games to compare{'; ' + share if share else ''})"
    if other["win_rate_ci"][1] < main["win_rate_ci"][0]:
        return f"{rates}: worse (intervals apart)"
    if other["win_rate_ci"][0] > main["win_rate_ci"][1]:
        return f"{rates}: better (intervals apart)"
    share = _won_share(main, other, base)
    return f"{rates}: no difference the intervals can show" + (f" ({share})" if share else "")


def _won_share(main: dict, other: dict, base: str) -> str:
    """``games won: W of N [lo, hi] vs <base> W of N [lo, hi], <change>`` (Wilson 95% intervals
    of the share of all games won), or '' when either side played no game."""
    from baselines.tournament import wilson

    n_main, n_other = (sum(r[k] for k in ("won", "drawn", "lost")) for r in (main, other))
    if not n_main or not n_other:
        return ""
    lo_m, hi_m = wilson(main["won"], n_main)
    lo_o, hi_o = wilson(other["won"], n_other)
    change = ("fewer, intervals apart" if hi_o < lo_m else "more, intervals apart" if lo_o > hi_m
              else "no difference the intervals can show")
    return (f"games won: {other['won']} of {n_other} [{lo_o:.2f}, {hi_o:.2f}] vs {base} {main['won']} of {n_main} "
            f"[{lo_m:.2f}, {hi_m:.2f}], {change}")


def _version_line(result: dict) -> str:
    """Which MuJoCo the recorded games were played under, and a warning when the renderer's differs:
    a game's course changes with MuJoCo's minor version (4.1 to 4.2 changes this page's games), so
    replaying a record under another version gives other records (issue 33;
    ``benchmarks/soccer_rescore.py`` plays the runs again on fresh seeds)."""
    import mujoco

    played = result["machine"].get("mujoco", "unknown")
    line = f"The games were played under MuJoCo {played}."
    if played != mujoco.__version__:
        line += (f" **This page was rendered under MuJoCo {mujoco.__version__}: the same seeded games played "
                 f"under it give other records** (a game's course changes with MuJoCo's version); "
                 f"[soccer_rescore.md](soccer_rescore.md) plays the runs again, on fresh seeds, under the "
                 f"version it names.")
    return line


def render(result: dict, doc: str) -> None:
    data = result["data"]
    s = data["settings"]
    out = [
        "# Soccer twos: report 002's self-play study, on a laptop",
        "",
        f"Written by `benchmarks/soccer_study.py` from `benchmarks/results/soccer_study.json` "
        f"(measured {result['date'][:10]}, `{result['command']}`, on {result['machine'].get('cpu', 'this machine')}).",
        "",
        f"Each learner trained by self-play (an ML-Agents-style opponent pool) seeds {', '.join(map(str, s['seeds']))} "
        f"of the tournament variant(s) ({', '.join(f'`{v}`' for v in s.get('tournament_variants', ['main']))}) and "
        f"seed(s) {', '.join(map(str, s.get('ablation_seeds', s['seeds'])))} of each other variant, "
        f"{s['jobs']} run(s) at a time on this 2-core machine; env steps per run: "
        + ", ".join(f"{NAMES[l]} {n:,}" for l, n in s["budgets"].items())
        + f". Games: first goal wins, {s['max_cycles']} steps at most, {s['games_per_side']} seeded games per pair "
        "and side. Intervals are Wilson 95% intervals of the win rate over decided games.",
        "",
        _version_line(result),
        "",
        "## Table 1, again",
        "",
        "| learner | variant | vs random (W–D–L) | win rate vs random | vs scripted (W–D–L) | win rate vs scripted "
        "| vs other learners (W–D–L) | win rate vs learners | report 002 | longest run (min) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    ranked = s.get("tournament_variants", ["main"])
    for v in data["learners"].values():
        out.append(f"| {NAMES[v['learner']]} | {v['variant']} | {_wdl(v['vs_random'])} | {_rate(v['vs_random'])} | "
                   f"{_wdl(v['vs_scripted'])} | {_rate(v['vs_scripted'])} | {_wdl(v['vs_learners'])} | "
                   f"{_rate(v['vs_learners'])} | {REPORT_002[v['learner']] if v['variant'] in ranked else ''} | "
                   f"{v['wall_s_max'] / 60:.1f} |")
    out += ["", "## Verdict", ""]
    for line in verdict(data["learners"], ranked):  # a blank line after a sentence, and after a list
        if not line.startswith("- ") and out[-1].startswith("- "):
            out.append("")
        out += [line] if line.startswith("- ") else [line, ""]
    out += [""]
    broken = [v for v in data["learners"].values() if v.get("broken")]
    if broken and s.get("broken"):
        n = s["broken_games_per_side"]
        out += ["## A broken teammate", "",
                f"Every tournament run against each built-in team, {n} seeded games a side, with one of its own "
                "players' drive dead from the kickoff (`dead(<side>_<role>)`: the player cannot move); the healthy "
                "records are the tournament's. W–D–L pooled over seeds.", "",
                "| team | variant | " + " | ".join(f"{c} vs {o}" for c in ["healthy"] + [f"{r} dead" for r in s["broken"]]
                                                    for o in ("random", "scripted")) + " |",
                "|---|---|" + "---:|" * (2 * (1 + len(s["broken"])))]
        rows = [(NAMES[v["learner"]], v["variant"], v, v["broken"]) for v in broken]
        if data.get("scripted", {}).get("healthy"):
            rows.append(("scripted", "", data["scripted"]["healthy"], data["scripted"]["broken"]))
        for name, variant, healthy, dead in rows:
            cells = [_wdl(healthy[f"vs_{o}"]) for o in ("random", "scripted")]
            cells += [_wdl(dead[role][f"vs_{o}"]) for role in s["broken"] for o in ("random", "scripted")]
            out.append(f"| {name} | {variant} | " + " | ".join(cells) + " |")
        out += [""] + [f"{line}\n" for line in broken_lines(data["learners"], data.get("scripted", {}))]
    out += ["## Runs", "", "| run | env steps/s | wall (min) | episodes | final Elo | vs random | vs scripted | rating (μ) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in data["runs"].items():
        rating = "" if not r.get("rating") else f"{r['rating']['mu']:.1f}"
        elo = "" if r["elo"] is None else f"{r['elo']:.0f}"
        out.append(f"| {name} | {r['env_steps_per_s']:.0f} | {r['wall_s'] / 60:.1f} | {r['episodes']} | {elo} | "
                   f"{_wdl(r['vs_random'])} | {_wdl(r['vs_scripted'])} | {rating} |")
    os.makedirs(os.path.dirname(doc) or ".", exist_ok=True)
    for variant, tournament in data.get("tournaments", {}).items():
        heatmap = tournament.get("heatmap")
        out += ["", f"## Tournament: `{variant}`", "", "| team | mu | sigma | ordinal |", "|---|---:|---:|---:|"]
        for team, r in sorted(tournament["ratings"].items(), key=lambda kv: -kv[1]["ordinal"]):
            out.append(f"| {team} | {r['mu']:.2f} | {r['sigma']:.2f} | {r['ordinal']:.2f} |")
        out += ["", "Ratings: OpenSkill's Plackett–Luce model over the games in their seeded order (ordinal = mu − 3 sigma)."]
        # the figure and the videos go beside the page, to be committed with it; a re-render after the
        # run's own files are gone (--render on another machine) keeps the copies already there
        figure = os.path.splitext(doc)[0] + f"_{variant}_win_rates.png"
        if heatmap and os.path.exists(heatmap):
            shutil.copyfile(heatmap, figure)
        if os.path.exists(figure):
            out += ["", f"![win rates of every pairing]({os.path.basename(figure)})"]
        folder = os.path.splitext(doc)[0] + f"_videos_{variant}"
        videos = tournament.get("videos", {})
        if videos and all(os.path.exists(v) for v in videos.values()):  # small (about 0.1 MB a game)
            shutil.rmtree(folder, ignore_errors=True)
            os.makedirs(folder)
            for path in videos.values():
                shutil.copyfile(path, os.path.join(folder, os.path.basename(path)))
        links = [f"[{pairing}]({os.path.basename(folder)}/{os.path.basename(path)})" for pairing, path in videos.items()
                 if os.path.exists(os.path.join(folder, os.path.basename(path)))]
        if links:
            out += ["", "Each pairing's first game: " + ", ".join(links) + "."]
        out += [""]
    with open(doc, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    import sys

    try:
        main()
    except ValueError as error:  # a bad --out or --archive (a symlink in it, a bad record): one line
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
