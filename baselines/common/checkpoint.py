"""Checkpoint files: one self-contained zip per checkpoint, written atomically, checked on load.

A checkpoint ``<name>.zip`` is the learner's own archive (an SB3 model zip, a
:class:`~baselines.common.independent.Team` zip, or an off-policy learner's zip holding
``learner.pt``) with two entries added:

* ``pz_faultyrobots/checkpoint.json`` — the format version, the algorithm, the run's configs
  (what ``config.json`` holds: env id and kwargs, run options, hyperparameters), the agents (slots)
  and their observation and action shapes, and the run's counters (env steps, slot steps,
  episodes, fired trainer faults);
* ``pz_faultyrobots/resume.pt`` — what an exact resume restores (torch, numpy and Python random
  states, every env copy's streams and episode count, the learner's streams, a self-play pool).

SB3 reads only its own entries, so ``PPO.load("final.zip")`` still works. The zip is written under
a temporary name and renamed into place once complete: a checkpoint that exists is whole, and a
copy of it taken out of its run directory still evaluates and resumes. Checkpoints of earlier
versions (counters in ``<name>.json`` and random states in ``<name>.resume.pt`` beside the zip,
configs in the run directory's ``config.json``) are read too.

:func:`read_checkpoint` checks a file before anything loads it and raises :class:`CheckpointError`
(a ``ValueError``) with one line naming the file and what is wrong: missing, a directory, empty,
not a zip or truncated, saved by another algorithm, or for another env.

**A checkpoint is data.** Every ``.pt`` member is read by :func:`load_data`, which is
``torch.load(weights_only=True)`` with numpy's array reconstruction as the only extra globals: a
member that would import or call anything else (a ``__reduce__`` payload) is refused with a
:class:`CheckpointError` before any of it runs. SB3's zips are read without their pickled
``data`` entries (:mod:`baselines.common.sb3_runner`).
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import pickle
import re
import zipfile

import numpy as np
import torch

META = "pz_faultyrobots/checkpoint.json"
RESUME = "pz_faultyrobots/resume.pt"
FORMAT = 2  # 1: version 0.1's sidecar files


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used, with one line saying why."""


def _bytes(*args):
    """``bytes`` as a checkpoint may call it (an empty array's payload), never ``bytes(n)``, which
    would allocate whatever ``n`` says."""
    if args and not isinstance(args[0], (bytes, bytearray, str)):
        raise pickle.UnpicklingError(f"Unsupported operand bytes({type(args[0]).__name__})")
    return bytes(*args)


def _numpy_globals() -> list:
    """What a pickled numpy array needs: its class, its dtype (and the dtype classes its state
    builds) and the reconstruct function; object arrays are not among them."""
    try:
        from numpy._core.multiarray import _reconstruct
    except ImportError:  # numpy < 2
        from numpy.core.multiarray import _reconstruct
    dtypes = sorted({type(np.dtype(c)) for c in "?bBhHiIlLqQefdgFDG"} - {np.dtype}, key=str)
    return [_reconstruct, np.ndarray, np.dtype, *dtypes, (_bytes, "builtins.bytes")]


#: The globals a checkpoint member may name beyond torch's weights-only set: numpy arrays (random
#: states, replay buffers) and ``bytes`` (an empty array's payload). Nothing that runs code.
SAFE_GLOBALS = _numpy_globals()


def load_data(source, name: str, map_location="cpu"):
    """``torch.load(source, weights_only=True)`` allowing :data:`SAFE_GLOBALS` only: tensors,
    numpy arrays, numbers, strings and containers. ``name`` says what is read in the one-line
    :class:`CheckpointError` raised for a member that holds anything else (code) or is corrupt."""
    try:
        with torch.serialization.safe_globals(SAFE_GLOBALS):
            return torch.load(source, weights_only=True, map_location=map_location)
    except pickle.UnpicklingError as error:
        found = re.search(r"(Unsupported global: GLOBAL \S+|Unsupported operand \S+|[^\n]*WeightsUnpickler error: [^\n]*)",
                          str(error))
        what = found.group(1).replace("WeightsUnpickler error: ", "").strip() if found else "not plain data"
        raise CheckpointError(f"{name} holds more than tensors, arrays and numbers ({what}): a checkpoint must be "
                              "data, not code; refusing to load it") from None
    except (RuntimeError, EOFError, ValueError, KeyError, AttributeError, IndexError, TypeError) as error:
        raise CheckpointError(f"{name} is corrupt or not a torch file ({type(error).__name__}: "
                              f"{str(error).splitlines()[0] if str(error) else 'no detail'})") from None


def write_checkpoint(path: str, save, meta: dict, resume: dict) -> str:
    """Write a checkpoint at ``path`` atomically: ``save(tmp)`` writes the learner's zip, the
    metadata and resume state are added to it, and the finished file is renamed into place."""
    folder, name = os.path.split(path)
    tmp = os.path.join(folder, f".{name}.tmp")
    try:
        save(tmp)
        buffer = io.BytesIO()
        torch.save(resume, buffer)
        with zipfile.ZipFile(tmp, "a") as archive:
            archive.writestr(META, json.dumps({"format": FORMAT, **meta}, indent=2, default=str))
            archive.writestr(RESUME, buffer.getvalue())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def read_checkpoint(path: str, algo: str | None = None, env_id: str | None = None,
                    env_kwargs: dict | None = None) -> dict:
    """The checkpoint's metadata (``algo``, ``configs``, ``counters``, ``agents``...), after checking
    that ``path`` is a whole checkpoint and, when given, of ``algo`` and for ``env_id`` with
    ``env_kwargs`` (the kwargs that shape the spaces: partition, observation and action types)."""
    path = str(path)
    if not os.path.exists(path):
        raise CheckpointError(f"checkpoint {path} does not exist")
    if os.path.isdir(path):
        raise CheckpointError(f"checkpoint {path} is a directory; give a checkpoint file (<run>/checkpoints/final.zip)")
    if os.path.getsize(path) == 0:
        raise CheckpointError(f"checkpoint {path} is empty (0 bytes)")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
            names = set(archive.namelist())
            meta = json.loads(archive.read(META)) if META in names else None
    except (zipfile.BadZipFile, EOFError, OSError, json.JSONDecodeError) as error:
        raise CheckpointError(f"checkpoint {path} is truncated or not a checkpoint (not a whole zip archive: {error})") \
            from None
    if bad is not None:
        raise CheckpointError(f"checkpoint {path} is corrupt (entry {bad} fails its checksum)")
    if meta is not None:
        _check_meta(meta, path)
    if meta is None:
        if not os.path.exists(os.path.splitext(path)[0] + ".json"):  # an earlier version's counters sidecar
            raise CheckpointError(f"checkpoint {path} is truncated or not a checkpoint (it holds no {META}; "
                                  "the end of a cut file can look like a smaller zip)")
        meta = _legacy_meta(path)
        _check_meta(meta, path)
    meta["path"] = path
    if algo is not None and meta.get("algo") and meta["algo"] != algo:
        raise CheckpointError(f"checkpoint {path} holds a {meta['algo']} model, not {algo}; "
                              f"use --algo {meta['algo']} (or another checkpoint)")
    saved_env = meta.get("configs", {}).get("EnvConfig", {})
    if env_id is not None and saved_env.get("env_id") and saved_env["env_id"] != env_id:
        raise CheckpointError(f"checkpoint {path} was trained on {saved_env['env_id']}, not {env_id}")
    if env_kwargs is not None and saved_env:
        differ = {k: (saved_env.get("env_kwargs", {}).get(k), v) for k, v in env_kwargs.items()
                  if k in SHAPING_KWARGS and saved_env.get("env_kwargs", {}).get(k, v) != v}
        if differ:
            raise CheckpointError(f"checkpoint {path} was trained with " + ", ".join(
                f"{k}={a!r} (not {b!r})" for k, (a, b) in differ.items()))
    return meta


def _check_meta(meta, path: str) -> None:
    """Refuse metadata that is not what :func:`write_checkpoint` writes: a JSON object whose
    ``configs`` maps config names to objects, ``counters`` an object, ``algo`` a string."""
    if not isinstance(meta, dict):
        raise CheckpointError(f"checkpoint {path} is not a checkpoint of this package ({META} holds a "
                              f"{type(meta).__name__}, not an object)")
    for key, kind in (("configs", dict), ("counters", dict), ("spaces", dict), ("algo", str), ("agents", list)):
        if key in meta and meta[key] is not None and not isinstance(meta[key], kind):
            raise CheckpointError(f"checkpoint {path} is not a checkpoint of this package ({META}'s {key!r} is a "
                                  f"{type(meta[key]).__name__}, not a{'n' if kind is dict else ''} "
                                  f"{'object' if kind is dict else kind.__name__})")
    bad = [k for k, v in meta.get("configs", {}).items() if not isinstance(v, dict)]
    if bad:
        raise CheckpointError(f"checkpoint {path} is not a checkpoint of this package ({META}'s configs "
                              f"{', '.join(map(str, bad))} are not objects)")


#: Env kwargs that change the agents or their spaces: a checkpoint only fits an env with the same.
SHAPING_KWARGS = ("partition", "agent_obsk", "obs_type", "action_type", "frame_stack", "fault_observation",
                  "include_cfrc_ext_in_observation", "exclude_current_positions_from_observation")


def check_resume(algo: str, env_cfg, run_cfg) -> dict:
    """The metadata of ``run_cfg.resume``, after checking that a run of ``algo`` on ``env_cfg``
    in ``run_cfg.mode`` can continue from it."""
    meta = read_checkpoint(run_cfg.resume, algo, env_cfg.env_id, dict(env_cfg.env_kwargs))
    if meta.get("policy_only"):
        raise CheckpointError(f"checkpoint {run_cfg.resume} is a policy-only export (a pretrained policy): it holds "
                              "no optimiser or resume state; resume from its run's own checkpoint")
    mode = meta.get("configs", {}).get("RunConfig", {}).get("mode")
    if mode and mode != run_cfg.mode:
        raise CheckpointError(f"checkpoint {run_cfg.resume} was trained in --mode {mode}, not {run_cfg.mode}")
    return meta


#: Run options a resumed run never takes from the run it resumes.
FRESH_ON_RESUME = {"RunConfig": ("total_timesteps", "resume", "run_name", "trust_checkpoint")}


def resume_configs(checkpoint: str, configs: list, given: set[str] | None) -> list:
    """The configs in force for a run resumed from ``checkpoint``.

    ``given``: the options set on the command line, as ``"ClassName.field"``; they apply, every
    other value comes from the configs saved in the checkpoint (``None``: the configs are taken as
    they are, as library callers pass them). Fields a config lists in ``STRUCTURE`` (network
    shapes) must equal the saved ones: a ``ValueError`` says which differ.
    """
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


def resume(algo: str, configs: list, given: set[str] | None):
    """``(configs, meta)`` for a run of ``algo`` continuing from its ``RunConfig.resume``: the
    configs in force (:func:`resume_configs`) after checking that the
    checkpoint is whole and of ``algo``, and its metadata after checking that it fits the env and
    mode in force."""
    def find(items, name):
        return next(c for c in items if type(c).__name__ == name)

    path = find(configs, "RunConfig").resume
    read_checkpoint(path, algo)
    configs = resume_configs(path, configs, given)
    return configs, check_resume(algo, find(configs, "EnvConfig"), find(configs, "RunConfig"))


def check_spaces(meta: dict, venv) -> None:
    """Refuse a checkpoint whose slots or spaces differ from ``venv``'s (one line, naming both)."""
    saved = meta.get("spaces")
    if not saved:
        return
    mine = {"agents": list(venv.layout.agents), "obs_shape": list(venv.observation_space.shape),
            "action_shape": list(venv.action_space.shape)}
    differ = [k for k in mine if saved.get(k) is not None and list(saved[k]) != mine[k]]
    if differ:
        raise CheckpointError(f"checkpoint {meta['path']} does not fit this env: " + "; ".join(
            f"{k} {saved[k]} in the checkpoint, {mine[k]} here" for k in differ))


def read_resume(path: str) -> dict:
    """The resume state of a checkpoint (``{}`` if it has none)."""
    with zipfile.ZipFile(path) as archive:
        if RESUME in archive.namelist():
            state = load_data(io.BytesIO(archive.read(RESUME)), f"checkpoint {path}'s {RESUME}")
            return _checked_resume(state, path)
    sidecar = os.path.splitext(path)[0] + ".resume.pt"  # before the resume state moved into the zip
    return _checked_resume(load_data(sidecar, f"resume state {sidecar}"), sidecar) if os.path.exists(sidecar) else {}


def _checked_resume(state, path: str) -> dict:
    if not isinstance(state, dict) or ("global" not in state and state):
        raise CheckpointError(f"checkpoint {path}'s resume state is not one this package wrote (no global random "
                              "states)")
    return state


def _legacy_meta(path: str) -> dict:
    """Metadata of a checkpoint written before it held its own: the files beside it and the run's
    ``config.json``."""
    counters = {}
    sidecar = os.path.splitext(path)[0] + ".json"
    if os.path.exists(sidecar):
        with open(sidecar) as f:
            counters = json.load(f)
    config = {}
    config_path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(path))), "config.json")
    if os.path.exists(config_path):
        with open(config_path) as f:
            config = json.load(f)
    if not isinstance(counters, dict) or not isinstance(config, dict):
        raise CheckpointError(f"checkpoint {path} is not a checkpoint of this package (its sidecar {sidecar} or its "
                              f"run's {config_path} is not a JSON object)")
    configs = {k: v for k, v in config.items() if k[:1].isupper()}
    return {"format": 1, "algo": config.get("algo"), "configs": configs, "agents": config.get("agents"),
            "counters": counters}


def newest_checkpoint(run_dir: str) -> tuple[str, int] | None:
    """``(path, env step)`` of the newest ``--checkpoint-every`` checkpoint (``step_<N>.zip``) in
    ``run_dir``'s ``checkpoints/``, or None: where a killed run continues."""
    folder = os.path.join(run_dir, "checkpoints")
    steps = [int(n[5:-4]) for n in (os.listdir(folder) if os.path.isdir(folder) else [])
             if n.startswith("step_") and n.endswith(".zip")]
    return (os.path.join(folder, f"step_{max(steps)}.zip"), max(steps)) if steps else None
