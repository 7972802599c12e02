"""Pretrained policies shipped with the package, loadable by name: ``pretrained:<name>``.

Every command that takes a checkpoint (``evaluate``, ``watch``, ``tournament``,
:func:`baselines.policies.load_policy`) also takes ``pretrained:<name>``, as
rl-baselines3-zoo does for its trained agents::

    python -m baselines evaluate pretrained:mappo-ant-4x2 --faults none --faults "dead(leg_1)"
    python -m baselines watch pretrained:mappo-ant-4x2-leg1-dead --faults "dead(leg_1)"

The policies are *policy-only exports* (:func:`export`) of checkpoints that the package's own
``train`` command wrote: the learner's weights without optimiser moments or replay/rollout data,
a few hundred kB each; they act, evaluate and play, but do not resume training. Each entry of
:data:`PRETRAINED` names the command that trained it; ``python -m baselines.pretrained build``
runs those commands, exports their checkpoints into ``baselines/pretrained/`` and records each
one's deterministic evaluation in ``index.json`` (faulty ant: healthy and with the front-left
leg dead; a soccer team: games against the random and the scripted team), which
``python -m baselines.pretrained list`` prints.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import shlex
import subprocess
import sys
import zipfile

from baselines.common.zoo import FOLDER, INDEX, PREFIX, PRETRAINED, names, path, resolve, sha256  # noqa: F401
from baselines.common.zoo import read_index as _index


def _strip_optimisers(state):
    """``state`` with every optimiser state dict's per-parameter moments dropped (its
    ``param_groups`` kept, so it still loads; torch's optimisers start their moments afresh)."""
    if isinstance(state, dict):
        if set(state) == {"state", "param_groups"}:
            return {"state": {}, "param_groups": state["param_groups"]}
        return {k: _strip_optimisers(v) for k, v in state.items()}
    return state


def export(checkpoint: str, out: str) -> str:
    """Write a policy-only copy of ``checkpoint`` at ``out``: its weights and metadata (marked
    ``policy_only``) without resume state, compressed. The package's own learners also lose
    their optimiser moments and rollout or replay data; SB3's models (PPO, A2C, a per-role team)
    keep their zips whole, since SB3's loader requires the optimiser. It loads wherever a
    checkpoint is read for acting (:func:`baselines.policies.load_policy`); ``--resume``
    refuses it."""
    import torch

    from baselines.common.checkpoint import META, RESUME, load_data, read_checkpoint
    from baselines.common.training import OWN_LEARNERS, SB3_LEARNERS

    meta = read_checkpoint(checkpoint)
    algo = meta.get("algo")
    if algo not in OWN_LEARNERS + SB3_LEARNERS:
        raise ValueError(f"checkpoint {checkpoint} holds a {algo} model; export takes "
                         f"{', '.join(OWN_LEARNERS + SB3_LEARNERS)}")
    entries = {}
    with zipfile.ZipFile(checkpoint) as archive:
        for name in archive.namelist():
            if name != RESUME:
                entries[name] = archive.read(name)
    saved = json.loads(entries[META])
    if algo in OWN_LEARNERS:
        learner = _strip_optimisers(load_data(io.BytesIO(entries["learner.pt"]), f"checkpoint {checkpoint}'s learner.pt"))
        if "buffer" in learner:
            learner["buffer"] = None  # replay or rollout data: the loader skips a missing one
        buffer = io.BytesIO()
        torch.save(learner, buffer)
        entries["learner.pt"] = buffer.getvalue()
    saved.update(policy_only=True, exported_from=os.path.basename(os.path.dirname(os.path.dirname(
        os.path.abspath(checkpoint)))) + "/" + os.path.basename(checkpoint))
    entries[META] = json.dumps(saved, indent=2, default=str).encode()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    tmp = out + ".tmp"
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    os.replace(tmp, out)
    return out


def _evaluate(file: str, episodes: int) -> dict:
    """Deterministic evaluation of ``file``: faulty ant's mean return, healthy and with leg_1
    dead; a soccer team's games against the random and the scripted team (``episodes`` on each
    side, first goal wins, 400 steps at most)."""
    from baselines.common.config import EnvConfig, from_dict
    from baselines.common.venvs import make_venv
    from baselines.common.training import evaluate, parse_conditions
    from baselines.policies import load_policy

    policy, meta = load_policy(file)
    env_cfg = from_dict(EnvConfig, meta["configs"]["EnvConfig"])
    if env_cfg.env_id == "soccer_twos-v0":
        from baselines import tournament

        options = tournament.env_options([file], 400)
        out = {}
        for other in ("random", "scripted"):
            games = tournament.play_games(tournament.schedule([file, other], episodes, seed=1000), options)
            mine = [(g.goals_blue, g.goals_purple) if g.blue == file else (g.goals_purple, g.goals_blue) for g in games]
            won, lost = sum(a > b for a, b in mine), sum(a < b for a, b in mine)
            out[f"vs {other}"] = {"won": won, "drawn": len(mine) - won - lost, "lost": lost, "games": len(mine)}
        return out
    results = evaluate(policy, lambda f: make_venv(env_cfg, f, n_envs=1, processes=False, monitor=False),
                       parse_conditions(["none", "dead(leg_1)"]), episodes, 1000)
    return {r["condition"]: {"mean_return": r["mean_return"], "std_return": r["std_return"],
                             "episodes": r["episodes"]} for r in results}


def _checkpoint_of(run_dir: str, which) -> str:
    """``final`` or the first ``step_<n>`` checkpoint at or after env step ``which``."""
    folder = os.path.join(run_dir, "checkpoints")
    if which == "final":
        return os.path.join(folder, "final.zip")
    steps = sorted(int(f[5:-4]) for f in os.listdir(folder) if f.startswith("step_") and f.endswith(".zip"))
    at = [s for s in steps if s >= which]
    if not at:
        raise FileNotFoundError(f"{folder} holds no checkpoint at or after env step {which} (steps: {steps})")
    return os.path.join(folder, f"step_{at[0]}.zip")


def build(selected, runs_dir: str, episodes: int) -> dict:
    """Train (each distinct command once), export and evaluate the ``selected`` policies; their
    index entries."""
    import glob

    index = _index()
    runs = {}
    for name in selected:
        spec = PRETRAINED[name]
        if spec["train"] not in runs:
            before = set(glob.glob(os.path.join(runs_dir, "*")))
            command = [sys.executable, "-m", "baselines", "train", *shlex.split(spec["train"]), "--runs-dir",
                       runs_dir, "--run-name", ""]
            print("$", " ".join(shlex.quote(c) for c in command), flush=True)
            subprocess.run(command, check=True)
            runs[spec["train"]] = max(set(glob.glob(os.path.join(runs_dir, "*"))) - before, key=os.path.getmtime)
        checkpoint = _checkpoint_of(runs[spec["train"]], spec["checkpoint"])
        file = export(checkpoint, path(name, check=False))
        index[name] = {"description": spec["description"],
                       "command": f"python -m baselines train {spec['train']}",
                       "checkpoint": spec["checkpoint"], "bytes": os.path.getsize(file), "sha256": sha256(file),
                       "evaluation": _evaluate(file, episodes)}
        print(f"{name}: {file} ({index[name]['bytes']} bytes); {index[name]['evaluation']}", flush=True)
        with open(INDEX, "w") as f:
            json.dump(index, f, indent=2)
    return index


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.pretrained", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="the pretrained policies and their evaluations")
    build_cmd = commands.add_parser("build", help="train, export and evaluate pretrained policies")
    build_cmd.add_argument("names", nargs="*", help=f"default: all ({', '.join(PRETRAINED)})")
    build_cmd.add_argument("--runs-dir", default="runs/pretrained")
    build_cmd.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args(argv)
    if args.command == "build":
        unknown = [n for n in args.names if n not in PRETRAINED]
        if unknown:
            parser.error(f"unknown pretrained policy {unknown[0]!r}; valid: {', '.join(PRETRAINED)}")
        build(args.names or list(PRETRAINED), args.runs_dir, args.episodes)
        return 0
    index = _index()
    for name in PRETRAINED:
        entry = index.get(name)
        where = f"{entry['bytes'] / 1e3:.0f} kB" if entry and name in names() else "not built"
        print(f"pretrained:{name} ({where}): {PRETRAINED[name]['description']}")
        for condition, result in (entry or {}).get("evaluation", {}).items():
            if "won" in result:  # a soccer team's games
                print(f"    [{condition}] won {result['won']}, drew {result['drawn']}, lost {result['lost']}")
            else:
                print(f"    [{condition}] {result['mean_return']:.1f} ± {result['std_return']:.1f} over "
                      f"{result['episodes']} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
