"""Where the pretrained policies lie: ``pretrained:<name>`` resolved to its file, checked against
the SHA-256 that ``index.json`` records (a path lookup in the bottom layer, so that every command
that loads a checkpoint takes the name without importing the commands that build them:
:mod:`baselines.pretrained` builds, exports and lists them)."""

from __future__ import annotations

import json
import os

PREFIX = "pretrained:"
FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "pretrained")
INDEX = os.path.join(FOLDER, "index.json")
#: one MAPPO run on faulty ant 4x2: healthy to 300k env steps, then the front-left leg dead to 600k
_ANT = ("--algo mappo --preset PAPER_R2 --env-kwargs '{\"partition\": \"4x2\"}' --n-envs 4 --seed 0 "
        "--eval-episodes 10 --total-timesteps 600000 --trainer-faults 'step=300000:dead(leg_1)' "
        "--checkpoint-every 300000")
#: the soccer study's per-role PPO recipe (benchmarks/soccer_study.py): team rewards, the three
#: dense terms for both roles, a kickoff curriculum over the first half, self-play whose draws are
#: the random team half of the time
_SOCCER = ("--algo ppo --env-id soccer_twos-v0 --env-kwargs '" + json.dumps({
    "obs_type": "vector", "reward_mode": "team", "max_cycles": 400,
    "shaping": ["ball_to_goal", "approach_ball", "behind_ball"], "shaping_roles": ["striker", "goalie"],
    "shaping_weights": {"ball_to_goal": 0.05, "approach_ball": 0.01, "behind_ball": 0.05}}) + "' --n-envs 8 "
    "--agent-indicator --mode independent --self-play --save-steps 20000 --swap-steps 5000 --window 10 "
    "--random-ratio 0.5 --curriculum-advance 10 --curriculum-steps 750000 --algo-n-steps 128 --algo-batch-size 512 "
    "--algo-n-epochs 5 --algo-ent-coef 0.005 --algo-net-arch 128,128 --total-timesteps 1500000 --seed 0 "
    "--eval-episodes 10")
#: name -> what it is, the ``python -m baselines train`` arguments that make it, and the
#: checkpoint of that run to export (``final``, or the env step of a ``--checkpoint-every`` one)
PRETRAINED = {
    "mappo-ant-4x2": {
        "description": "MAPPO on faulty ant 4x2 (PAPER_R2), healthy: 300k env steps",
        "train": _ANT,
        "checkpoint": 300000,
    },
    "mappo-ant-4x2-leg1-dead": {
        "description": "the same run, 300k env steps more with the front-left leg (leg_1) dead",
        "train": _ANT,
        "checkpoint": "final",
    },
    "ppo-soccer-team": {
        "description": "per-role PPO (a striker and a goalie network), self-play on soccer twos: 1.5M env steps",
        "train": _SOCCER,
        "checkpoint": "final",
    },
}


def names() -> list[str]:
    """The pretrained policies present in this installation."""
    return sorted(n for n in PRETRAINED if os.path.exists(path(n, check=False)))


def path(name: str, check: bool = True) -> str:
    """The file of pretrained policy ``name``; ``ValueError`` naming the valid names if unknown."""
    if name not in PRETRAINED:
        raise ValueError(f"unknown pretrained policy {name!r}; valid: {', '.join(sorted(PRETRAINED))}")
    file = os.path.join(FOLDER, f"{name}.zip")
    if check and not os.path.exists(file):
        raise ValueError(f"pretrained policy {name!r} is not in this installation ({file}); build it with "
                         "python -m baselines.pretrained build")
    if check:
        expected = read_index().get(name, {}).get("sha256")
        if not expected:
            raise ValueError(f"pretrained policy {name!r} has no recorded SHA-256 in {INDEX}; rebuild it with "
                             "python -m baselines.pretrained build")
        if sha256(file) != expected:
            raise ValueError(f"pretrained policy {name!r} ({file}) does not match its recorded SHA-256: the file was "
                             "changed or replaced; reinstall the package or rebuild it")
    return file


def sha256(file: str) -> str:
    """The SHA-256 of ``file``'s bytes, in hex."""
    import hashlib

    digest = hashlib.sha256()
    with open(file, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_index() -> dict:
    """``index.json``: what each built policy is, its evaluation and its SHA-256."""
    if not os.path.exists(INDEX):
        return {}
    with open(INDEX) as f:
        return json.load(f)


def resolve(checkpoint: str) -> str:
    """``checkpoint`` itself, or the file of ``pretrained:<name>``."""
    checkpoint = str(checkpoint)
    if checkpoint.startswith(PREFIX):
        return path(checkpoint[len(PREFIX):])
    return checkpoint
