"""Typed run configurations: dataclasses whose fields document themselves and parse from a CLI.

Every field carries its help text in ``metadata["help"]``; :func:`add_arguments` turns a
dataclass into ``argparse`` options (``--n-steps``, ``--no-normalize`` ...) and
:func:`from_namespace` back into the dataclass, so one definition serves the code, the command
line and the ``config.json`` saved with every run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import typing
from typing import Any

from pz_faultyrobots.faults import Fault


def option(default, help: str, **kwargs):
    """A dataclass field with its documentation (``help``) attached."""
    if isinstance(default, (list, dict, tuple)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata={"help": help, **kwargs})
    return dataclasses.field(default=default, metadata={"help": help, **kwargs})


@dataclasses.dataclass
class EnvConfig:
    """Which env to train on, and how it is built."""

    env_id: str = option("faulty_ant-v0", "registered env id (faulty_ant-v0, soccer_twos-v0)")
    env_kwargs: dict = option({}, "keyword arguments of the env, as JSON (e.g. '{\"partition\": \"4x2\"}')")
    preset: str = option("", "faulty ant reward preset applied before env_kwargs: '', 'PAPER_R1' or 'PAPER_R2'")
    faults: list = option([], "faults of the env from the start, one-line form, e.g. 'dead(leg_1)'")
    n_envs: int = option(4, "env copies (each contributes one slot per agent)")
    processes: bool = option(False, "run each env copy in its own worker process")
    agent_indicator: bool = option(False, "append a one-hot agent id to every observation")

    def make_kwargs(self) -> dict:
        """The env's keyword arguments: the preset, then ``env_kwargs``, then ``faults``."""
        kwargs: dict[str, Any] = {}
        if self.preset:
            from pz_faultyrobots.ant import faulty_ant

            if self.preset not in ("PAPER_R1", "PAPER_R2"):
                raise ValueError(f"Unknown preset {self.preset!r}; valid: PAPER_R1, PAPER_R2")
            kwargs.update(getattr(faulty_ant, self.preset))
        kwargs.update(self.env_kwargs)
        if self.faults:
            kwargs["faults"] = [str(Fault.parse(f)) if isinstance(f, str) else str(f) for f in self.faults]
        return kwargs


@dataclasses.dataclass
class RunConfig:
    """What every training run has, whatever the algorithm."""

    total_timesteps: int = option(100_000, "env steps to train for, counted per slot (SB3's convention)")
    mode: str = option("shared", "'shared': one policy for every agent; 'independent': one model per agent")
    seed: int = option(0, "seed of the networks, the env copies and the fault draws")
    runs_dir: str = option("runs", "parent folder of the run directory")
    run_name: str = option("", "run directory name (default: <env>__<algo>__<seed>__<time>)")
    trainer_faults: list = option(
        [], "faults applied to every copy during training: 'episode=N:FAULT;FAULT' or 'step=N:FAULT'"
    )
    eval_every: int = option(0, "evaluate every this many env steps (0: only at the end)")
    eval_episodes: int = option(5, "episodes per evaluation and condition")
    eval_faults: list = option([], "extra evaluation conditions, each a ';'-separated fault list ('none' for healthy)")
    checkpoint_every: int = option(0, "save a checkpoint every this many env steps (0: only at the end)")
    resume: str = option("", "checkpoint (.zip) to continue from, keeping its step and episode counters")
    progress: bool = option(True, "show a progress bar")
    device: str = option("cpu", "torch device")


def _parse_value(kind, text: str):
    origin = typing.get_origin(kind) or kind
    if origin is bool:
        return text.lower() in ("1", "true", "yes")
    if origin is dict:
        value = json.loads(text)
        if not isinstance(value, dict):
            raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
        return value
    return origin(text)


def add_arguments(parser: argparse.ArgumentParser, config_cls, prefix: str = "") -> None:
    """Add one option per field of ``config_cls`` to ``parser``."""
    hints = typing.get_type_hints(config_cls)
    for field in dataclasses.fields(config_cls):
        name = "--" + (prefix + field.name).replace("_", "-")
        kind = hints[field.name]
        help_text = field.metadata.get("help", "")
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        if kind is bool:
            parser.add_argument(name, dest=prefix + field.name, action=argparse.BooleanOptionalAction,
                                default=default, help=help_text)
        elif typing.get_origin(kind) is list or kind is list:
            parser.add_argument(name, dest=prefix + field.name, action="append", default=None,
                                help=f"{help_text} (repeatable)")
        else:
            parser.add_argument(name, dest=prefix + field.name, default=default,
                                type=lambda text, k=kind: _parse_value(k, text), help=help_text)


def from_namespace(config_cls, namespace: argparse.Namespace, prefix: str = ""):
    """Build ``config_cls`` from the parsed options added by :func:`add_arguments`."""
    values = {}
    for field in dataclasses.fields(config_cls):
        value = getattr(namespace, prefix + field.name)
        if value is None and field.default is dataclasses.MISSING:
            value = field.default_factory()
        values[field.name] = value
    return config_cls(**values)


def to_dict(*configs) -> dict:
    """The configs as one JSON-ready dict keyed by class name."""
    return {type(c).__name__: dataclasses.asdict(c) for c in configs}


def from_dict(config_cls, data: dict):
    """Rebuild ``config_cls`` from :func:`to_dict`'s entry, ignoring unknown keys."""
    names = {f.name for f in dataclasses.fields(config_cls)}
    return config_cls(**{k: v for k, v in data.items() if k in names})
