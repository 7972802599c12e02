"""Typed run configurations: dataclasses whose fields document themselves and parse from a CLI.

Every field carries its help text in ``metadata["help"]`` and its valid values (``low``,
``high``, ``choices``), checked by :func:`validate` when a config is built; the CLI
(:mod:`baselines.__main__`) turns the fields into options (``--n-steps``, ``--no-progress``...),
so one definition serves the code, the command line and the ``config.json`` saved with every run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import typing
from typing import Any

from pz_faultyrobots.faults import Fault


def option(default, help: str, *, low=None, high=None, low_open: bool = False, choices=None, **kwargs):
    """A dataclass field with its documentation (``help``) and valid values attached.

    ``low``/``high`` bound a number (``low_open``: ``low`` itself is not allowed), ``choices``
    lists the valid values; :func:`validate` checks them when the config is built.
    """
    rules = {k: v for k, v in dict(low=low, high=high, choices=choices).items() if v is not None}
    if low_open:
        rules["low_open"] = True
    metadata = {"help": help, **rules, **kwargs}
    if isinstance(default, (list, dict, tuple)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _rules(config_cls, name: str) -> dict:
    """The validation rules of field ``name``: the nearest class in the MRO that states any."""
    for cls in config_cls.__mro__:
        field = getattr(cls, "__dataclass_fields__", {}).get(name)
        if field is not None and any(k in field.metadata for k in ("low", "high", "choices")):
            return field.metadata
    return {}


def _range_text(rules: dict) -> str:
    low, high = rules.get("low"), rules.get("high")
    if low is not None and high is not None:
        return f"in {'(' if rules.get('low_open') else '['}{low}, {high}]"
    if low is not None:
        return f"{'>' if rules.get('low_open') else '>='} {low}"
    return f"<= {high}"


def validate(config) -> None:
    """Check every field of ``config`` against its type and the rules given to :func:`option`.

    Raises ``ValueError``/``TypeError`` naming the field and its valid values. Config dataclasses
    call it from ``__post_init__``, so an invalid config is never built.
    """
    hints = typing.get_type_hints(type(config))
    for field in dataclasses.fields(config):
        value, kind = getattr(config, field.name), hints[field.name]
        origin = typing.get_origin(kind) or kind
        if origin is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
            object.__setattr__(config, field.name, value)
        if origin in (int, float, bool, str) and (not isinstance(value, origin) or
                                                  (origin is int and isinstance(value, bool))):
            raise TypeError(f"{field.name} must be {origin.__name__}, got {value!r}")
        if origin is float and not math.isfinite(value):
            raise ValueError(f"{field.name} must be a finite number, got {value!r}")
        rules = _rules(type(config), field.name)
        choices = rules.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"Unknown {field.name} {value!r}; valid: {', '.join(map(str, choices))}")
        low, high = rules.get("low"), rules.get("high")
        bad = (low is not None and (value < low or (rules.get("low_open") and value == low))) or (
            high is not None and value > high)
        if bad:
            raise ValueError(f"{field.name} must be {_range_text(rules)}, got {value!r}")


def parse_sizes(name: str, text: str) -> tuple[int, ...]:
    """``"64,64"`` -> ``(64, 64)``: hidden layer sizes, or a clear error."""
    try:
        sizes = tuple(int(s) for s in str(text).split(",") if s.strip())
    except ValueError:
        raise ValueError(f"{name} must be comma-separated layer sizes like '64,64', got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise ValueError(f"{name} needs at least one positive layer size, got {text!r}")
    return sizes


PRESETS = ("PAPER_R1", "PAPER_R2")
MODES = ("shared", "independent")


@dataclasses.dataclass
class EnvConfig:
    """Which env to train on, and how it is built."""

    env_id: str = option("faulty_ant-v0", "registered env id (faulty_ant-v0, soccer_twos-v0)")
    env_kwargs: dict = option({}, "keyword arguments of the env, as JSON (e.g. '{\"partition\": \"4x2\"}')")
    preset: str = option("", "faulty ant reward preset applied before env_kwargs: '', 'PAPER_R1' or 'PAPER_R2'")
    faults: list = option([], "faults of the env from the start, one-line form, e.g. 'dead(leg_1)'")
    n_envs: int = option(4, "env copies (each contributes one slot per agent)", low=1)
    processes: bool = option(False, "run each env copy in its own worker process")
    agent_indicator: bool = option(False, "append a one-hot agent id to every observation")

    def __post_init__(self):
        validate(self)
        if not isinstance(self.env_kwargs, dict):
            raise TypeError(f"env_kwargs must be a dict, got {self.env_kwargs!r}")
        if self.preset:
            if self.preset not in PRESETS:
                raise ValueError(f"Unknown preset {self.preset!r}; valid: {', '.join(PRESETS)} (or '' for none)")
            if "faulty_ant" not in self.env_id:
                raise ValueError(f"preset {self.preset!r} is a faulty ant reward setting; {self.env_id} has none "
                                 "(leave --preset out)")
        for fault in self.faults:
            Fault.parse(fault) if isinstance(fault, str) else fault

    def make_kwargs(self) -> dict:
        """The env's keyword arguments: the preset, then ``env_kwargs``, then ``faults``."""
        kwargs: dict[str, Any] = {}
        if self.preset:
            from pz_faultyrobots.ant import faulty_ant

            kwargs.update(getattr(faulty_ant, self.preset))
        kwargs.update(self.env_kwargs)
        if self.faults:
            kwargs["faults"] = [str(Fault.parse(f)) if isinstance(f, str) else str(f) for f in self.faults]
        return kwargs


@dataclasses.dataclass
class RunConfig:
    """What every training run has, whatever the algorithm."""

    total_timesteps: int = option(100_000, "env steps to train for in this run, all copies together (one per copy "
                                  "per step, in which every agent acts)", low=1)
    mode: str = option("shared", "'shared': one policy for every agent; 'independent': one model per agent "
                       "(SB3 learners; with --self-play one per role, striker and goalie)", choices=MODES)
    seed: int = option(0, "seed of the networks, the env copies and the fault draws", low=0)
    runs_dir: str = option("runs", "parent folder of the run directory")
    run_name: str = option("", "run directory name (default: <env>__<algo>__<seed>__<time>)")
    trainer_faults: list = option(
        [], "faults applied to every copy during training: 'episode=N:FAULT;FAULT' or 'step=N:FAULT' (env steps)"
    )
    eval_every: int = option(0, "evaluate every this many env steps (0: only at the end)", low=0)
    eval_episodes: int = option(5, "episodes per evaluation and condition", low=1)
    eval_faults: list = option([], "extra evaluation conditions, each a ';'-separated fault list ('none' for healthy)")
    checkpoint_every: int = option(0, "save a checkpoint every this many env steps (0: only at the end)", low=0)
    resume: str = option("", "checkpoint (.zip) to continue from: counters, random states, fired trainer faults, "
                         "replay buffer; options not given take the resumed run's values")
    keep_fired_faults: bool = option(True, "on resume, the trainer faults the resumed run fired stay in force "
                                     "(--no-keep-fired-faults: they are repaired)")
    save_buffer: bool = option(True, "off-policy learners: save the replay buffer with every checkpoint "
                               "(--no-save-buffer: smaller files; a resumed run first refills it with random steps)")
    progress: bool = option(True, "show a progress bar")
    device: str = option("cpu", "torch device: cpu, cuda (or cuda:N), or auto (cuda when available)")
    torch_threads: int = option(1, "torch's CPU threads in this process (0: torch's default, one per core); small "
                                "networks run fastest on one, and several on few cores slow each other down", low=0)

    def __post_init__(self):
        from baselines.common.training import TrainerFault, parse_conditions

        validate(self)
        if self.device != "auto" and self.device.split(":")[0] not in ("cpu", "cuda"):
            raise ValueError(f"Unknown device {self.device!r}; valid: cpu, cuda, cuda:N, auto")
        if self.device.startswith("cuda"):
            from baselines.common.nets import resolve_device

            resolve_device(self.device)  # SB3 would fall back to the CPU without a word
        for text in self.trainer_faults:
            TrainerFault.parse(text)
        parse_conditions(self.eval_faults)
        if self.run_name and not _RUN_NAME.fullmatch(self.run_name):
            raise ValueError(f"run_name must be one plain directory name (letters, digits, '.', '_', '-'; not "
                             f"starting with '.'), inside runs_dir; got {self.run_name!r}")
        if self.resume:
            from baselines.common.checkpoint import read_checkpoint

            read_checkpoint(self.resume)  # missing, a directory, empty, truncated: one line now, not later


#: A run name is one path component: no separators, no '..', nothing hidden.
_RUN_NAME = re.compile(r"[A-Za-z0-9_\-][A-Za-z0-9._\-]*")


def configure_torch(threads: int) -> None:
    """Set up torch for a training process: ``threads`` CPU threads (0: leave torch's default),
    and denormal floats flushed to zero (``torch.set_flush_denormal``). Values below 1.2e-38
    (attention weights far out in a softmax's tail, say) are computed several times slower than
    normal ones on x86 CPUs: a MAAC run on faulty ant slowed from 280 to 25 env steps/s as they
    appeared (measured: 1233 ms per update against 183 ms with them flushed)."""
    import torch

    torch.set_flush_denormal(True)
    if threads:
        torch.set_num_threads(threads)


#: Run options a resumed run never takes from the run it resumes.
FRESH_ON_RESUME = {"RunConfig": ("total_timesteps", "resume", "run_name")}


def resume_configs(checkpoint: str, configs: list, given: set[str] | None) -> list:
    """The configs in force for a run resumed from ``checkpoint``.

    ``given``: the options set on the command line, as ``"ClassName.field"``; they apply, every
    other value comes from the configs saved in the checkpoint (``None``: the configs are taken as
    they are, as library callers pass them). Fields a config lists in ``STRUCTURE`` (network
    shapes) must equal the saved ones: a ``ValueError`` says which differ.
    """
    from baselines.common.checkpoint import read_checkpoint

    saved = read_checkpoint(checkpoint)["configs"]
    out = []
    for config in configs:
        name = type(config).__name__
        data = saved.get(name)
        if data is not None and given is not None:
            fresh = FRESH_ON_RESUME.get(name, ())
            values = {f.name: (getattr(config, f.name) if f"{name}.{f.name}" in given or f.name in fresh
                               or f.name not in data else data[f.name]) for f in dataclasses.fields(config)}
            config = type(config)(**values)
        structure = getattr(type(config), "STRUCTURE", ())
        changed = [f for f in structure if data is not None and f in data and data[f] != getattr(config, f)]
        if changed:
            raise ValueError("cannot resume with a different " + ", ".join(
                f"{f} ({data[f]!r} in the checkpoint's run, {getattr(config, f)!r} given)" for f in changed))
        out.append(config)
    return out


def to_dict(*configs) -> dict:
    """The configs as one JSON-ready dict keyed by class name."""
    return {type(c).__name__: dataclasses.asdict(c) for c in configs}


def from_dict(config_cls, data: dict):
    """Rebuild ``config_cls`` from :func:`to_dict`'s entry, ignoring unknown keys."""
    names = {f.name for f in dataclasses.fields(config_cls)}
    return config_cls(**{k: v for k, v in data.items() if k in names})
