"""A checkpoint is data: no file the package reads can run code.

Every crafted file below carries a ``__reduce__`` payload that, if unpickled, writes a marker
file. Each is handed to every command (and library call) that loads it: ``evaluate``, ``watch``,
``tournament``, ``train --resume``, the experiments' rollouts and the pretrained export. The
marker must never appear. Where the payload sits in an entry the command reads, the command
refuses in one line (exit code 2); where it sits in an entry the package never reads (SB3's
pickled ``data``), the command works as with the clean file.

Run as a script (``python tests/test_safe_loading.py``) it prints how many of the crafted files
ran their payload under any command: the before/after count of issue 30.
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import sys
import zipfile

import pytest

pytest.importorskip("stable_baselines3")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STUDY = os.path.join(ROOT, "benchmarks", "archives", "soccer_study")
ANT = ["--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 20}', "--n-envs", "1"]
TRAIN = {
    "maddpg": ["--algo", "maddpg", *ANT, "--algo-learning-starts", "10", "--algo-batch-size", "8",
               "--total-timesteps", "30"],
    "ppo": ["--algo", "ppo", *ANT, "--algo-n-steps", "10", "--algo-batch-size", "20", "--algo-n-epochs", "1",
            "--total-timesteps", "20"],
}


class Payload:
    """Unpickled, it writes ``marker``: what a hostile checkpoint would do instead."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('ran')",))


def _torch_payload(marker: str) -> bytes:
    import torch

    buffer = io.BytesIO()
    torch.save({"config": {}, "state": Payload(marker)}, buffer)
    return buffer.getvalue()


def _rewrite(src: str, dst: str, replace: dict, drop=()) -> str:
    """Copy zip ``src`` to ``dst`` with the entries of ``replace`` swapped in (and ``drop`` left out)."""
    with zipfile.ZipFile(src) as archive:
        entries = {n: archive.read(n) for n in archive.namelist() if n not in drop}
    entries.update(replace)
    with zipfile.ZipFile(dst, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    return dst


def _sb3_data_payload(data: bytes, marker: str) -> bytes:
    """SB3's ``data`` JSON with its policy class (and spaces) replaced by the payload, pickled the way
    SB3 pickles them (cloudpickle, base64)."""
    import cloudpickle

    blob = base64.b64encode(cloudpickle.dumps(Payload(marker))).decode()
    loaded = json.loads(data)
    for key in ("policy_class", "observation_space", "lr_schedule"):
        loaded[key] = {":type:": "<class 'abc.ABCMeta'>", ":serialized:": blob}
    return json.dumps(loaded).encode()


def _sb3_member(zip_path: str, member: str, marker: str, inner: str | None = None) -> dict:
    """Replacement entries putting a payload in ``member`` of an SB3 zip (or of its team member ``inner``)."""
    with zipfile.ZipFile(zip_path) as archive:
        if inner is None:
            data = archive.read("data") if member == "data" else None
            return {member: _sb3_data_payload(data, marker) if member == "data" else _torch_payload(marker)}
        blob = archive.read(inner)
    tmp_in, tmp_out = io.BytesIO(blob), io.BytesIO()
    with zipfile.ZipFile(tmp_in) as src, zipfile.ZipFile(tmp_out, "w") as dst:
        for name in src.namelist():
            content = src.read(name)
            if name == member:
                content = _sb3_data_payload(content, marker) if member == "data" else _torch_payload(marker)
            dst.writestr(name, content)
    return {inner: tmp_out.getvalue()}


def _legacy(src: str, folder: str, marker: str) -> str:
    """A checkpoint of version 0.1 (metadata and resume state beside the zip) whose resume sidecar
    holds the payload."""
    from baselines.common.checkpoint import META, RESUME

    run = os.path.join(folder, "legacy_run")
    os.makedirs(os.path.join(run, "checkpoints"))
    with zipfile.ZipFile(src) as archive:
        meta = json.loads(archive.read(META))
    path = _rewrite(src, os.path.join(run, "checkpoints", "final.zip"), {}, drop=(META, RESUME))
    with open(os.path.join(run, "checkpoints", "final.json"), "w") as f:
        json.dump(meta["counters"], f)
    with open(os.path.join(run, "config.json"), "w") as f:
        json.dump({"algo": meta["algo"], "agents": meta.get("agents"), **meta["configs"]}, f)
    with open(os.path.join(run, "checkpoints", "final.resume.pt"), "wb") as f:
        f.write(_torch_payload(marker))
    return path


def _cli(argv, cwd):
    from baselines.__main__ import main

    here = os.getcwd()
    os.chdir(cwd)
    try:
        return main(argv)
    finally:
        os.chdir(here)


def _train(kind: str, folder: str) -> str:
    os.makedirs(folder, exist_ok=True)
    assert _cli(["train", "--no-progress", "--eval-episodes", "1", "--run-name", kind, "--runs-dir", folder,
                 *TRAIN[kind]], folder) == 0
    return os.path.join(folder, kind, "checkpoints", "final.zip")


def commands(path: str, algo: str, out: str) -> dict:
    """name -> what runs ``path``: each command (and library call) that loads a checkpoint."""
    from baselines.pretrained import export

    def rollouts():
        from baselines.experiment import rollouts as run

        return run(path, "PAPER_R2", "4x2", [], 1, seed=0)

    return {
        "evaluate": lambda: _cli(["evaluate", path, "--episodes", "1"], out),
        "watch": lambda: _cli(["watch", path, "--steps", "3", "--size", "64", "64", "--out",
                               os.path.join(out, "watch")], out),
        "resume": lambda: _cli(["train", "--no-progress", "--eval-episodes", "1", "--algo", algo, "--resume", path,
                                "--total-timesteps", "10", "--runs-dir", os.path.join(out, "runs")], out),
        "tournament": lambda: _cli(["tournament", path, "random", "--games", "1", "--max-cycles", "10", "--no-video",
                                    "--out", os.path.join(out, "tournament")], out),
        "rollouts": rollouts,
        "export": lambda: export(path, os.path.join(out, "exported.zip")),
    }


def crafted(folder: str) -> list[tuple[str, str, str, list[str]]]:
    """``(name, path, algo, commands)``: the crafted files, from freshly trained and shipped checkpoints."""
    from baselines.common.checkpoint import RESUME

    os.makedirs(folder, exist_ok=True)
    marker = os.path.join(folder, "MARKER")
    trained = {kind: _train(kind, os.path.join(folder, "trained")) for kind in TRAIN}
    soccer_team = os.path.join(STUDY, "ppo__main__s0", "checkpoints", "final.zip")
    soccer_own = os.path.join(STUDY, "maddpg__main__s0", "checkpoints", "final.zip")
    mappo = os.path.join(ROOT, "baselines", "pretrained", "mappo-ant-4x2.zip")
    out = []

    def add(name, src, algo, replace, cmds, drop=()):
        out.append((name, _rewrite(src, os.path.join(folder, f"{name}.zip"), replace, drop), algo, cmds))

    add("own_learner_pt", trained["maddpg"], "maddpg", {"learner.pt": _torch_payload(marker)},
        ["evaluate", "watch", "resume", "export"])
    add("own_resume_pt", trained["maddpg"], "maddpg", {RESUME: _torch_payload(marker)}, ["resume"])
    add("onpolicy_learner_pt", mappo, "mappo", {"learner.pt": _torch_payload(marker)},
        ["evaluate", "rollouts", "export"])
    add("sb3_data", trained["ppo"], "ppo", _sb3_member(trained["ppo"], "data", marker),
        ["evaluate", "watch", "resume", "rollouts"])
    add("sb3_policy_pth", trained["ppo"], "ppo", _sb3_member(trained["ppo"], "policy.pth", marker),
        ["evaluate", "resume"])
    add("sb3_resume_pt", trained["ppo"], "ppo", {RESUME: _torch_payload(marker)}, ["resume"])
    add("sb3_team_data", soccer_team, "ppo", _sb3_member(soccer_team, "data", marker, inner="agent_0.zip"),
        ["tournament", "evaluate"])
    add("sb3_team_policy_pth", soccer_team, "ppo", _sb3_member(soccer_team, "policy.pth", marker,
                                                               inner="agent_1.zip"), ["tournament"])
    add("soccer_own_learner_pt", soccer_own, "maddpg", {"learner.pt": _torch_payload(marker)}, ["tournament"])
    legacy = _legacy(trained["maddpg"], folder, marker)
    out.append(("legacy_resume_sidecar", legacy, "maddpg", ["resume"]))
    return out


# -- the tests -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("crafted"))
    return folder, {name: (path, algo, cmds) for name, path, algo, cmds in crafted(folder)}


#: crafted file -> the commands that read the poisoned entry, and so refuse it in one line
REFUSED = {
    "own_learner_pt": ("evaluate", "watch", "resume", "export"),
    "own_resume_pt": ("resume",),
    "onpolicy_learner_pt": ("evaluate", "rollouts", "export"),
    "sb3_policy_pth": ("evaluate", "resume"),
    "sb3_resume_pt": ("resume",),
    "sb3_team_policy_pth": ("tournament",),
    "soccer_own_learner_pt": ("tournament",),
    "legacy_resume_sidecar": ("resume",),
}
CASES = [(name, command) for name, commands_ in {
    "own_learner_pt": ["evaluate", "watch", "resume", "export"], "own_resume_pt": ["resume"],
    "onpolicy_learner_pt": ["evaluate", "rollouts", "export"], "sb3_data": ["evaluate", "watch", "resume", "rollouts"],
    "sb3_policy_pth": ["evaluate", "resume"], "sb3_resume_pt": ["resume"], "sb3_team_data": ["tournament", "evaluate"],
    "sb3_team_policy_pth": ["tournament"], "soccer_own_learner_pt": ["tournament"],
    "legacy_resume_sidecar": ["resume"]}.items() for command in commands_]


@pytest.mark.parametrize("name,command", CASES, ids=[f"{n}-{c}" for n, c in CASES])
def test_no_crafted_checkpoint_runs_code(files, tmp_path, capsys, name, command):
    folder, table = files
    path, algo, _ = table[name]
    marker = os.path.join(folder, "MARKER")
    run = commands(path, algo, str(tmp_path))[command]
    if command in REFUSED.get(name, ()):
        from baselines.common.checkpoint import CheckpointError

        if command in ("rollouts", "export"):  # library calls: the one-line error itself
            with pytest.raises(CheckpointError, match="data, not code"):
                run()
        else:
            assert run() == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "data, not code" in err[0] and "Traceback" not in err[0], err
    else:  # the payload sits where the package never reads: the command works as with a clean file
        result = run()
        if not isinstance(result, dict):
            assert result == 0, capsys.readouterr().err
    assert not os.path.exists(marker), f"{name} ran its payload under {command}"


def test_the_weights_only_sb3_policy_acts_as_sb3s_own_loader(files):
    """The policy built from the package's metadata and ``policy.pth`` alone picks exactly the actions
    of the model SB3's own loader restores (on files we trust: a fresh run and the study's team)."""
    import numpy as np
    from stable_baselines3 import A2C, PPO

    from baselines.common.independent import Team
    from baselines.policies import load_policy

    folder, _ = files
    cases = [(os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip"), PPO, False),
             (os.path.join(STUDY, "a2c__main__s0", "checkpoints", "final.zip"), A2C, True)]
    for path, algo_cls, team in cases:
        policy, _ = load_policy(path)
        reference = Team.load(algo_cls, path) if team else algo_cls.load(path)
        size = (reference.models[0] if team else reference).observation_space.shape[0]
        obs = np.random.default_rng(0).normal(size=(12, size)).astype(np.float32) * 3
        mine, _ = policy.predict(obs, deterministic=True)
        theirs, _ = reference.predict(obs, deterministic=True)
        assert np.array_equal(mine, theirs), path
        sampled = [policy.predict(obs, deterministic=False)[0] for _ in range(3)]
        assert any(not np.array_equal(s, mine) for s in sampled)  # a real distribution, not a constant


def test_a_resumed_sb3_run_reads_no_pickled_entry(files, tmp_path, capsys, monkeypatch):
    """Resuming PPO hands SB3 a replacement for every pickled entry of ``data``: SB3's own
    deserialiser is never called on one (it would print a warning or run the payload)."""
    from stable_baselines3.common import save_util

    folder, _ = files
    seen = []
    real = save_util.json_to_data

    def spy(json_string, custom_objects=None):
        data = json.loads(json_string)
        seen.append(sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v
                           and k not in (custom_objects or {})))
        return real(json_string, custom_objects)

    monkeypatch.setattr(save_util, "json_to_data", spy)
    path = os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip")
    assert _cli(["train", "--no-progress", "--eval-episodes", "1", "--algo", "ppo", "--resume", path,
                 "--total-timesteps", "10", "--runs-dir", str(tmp_path)], str(tmp_path)) == 0
    assert seen == [[]]


def test_the_replacements_are_what_sb3_would_unpickle(files):
    """On files we trust (a fresh PPO run, the soccer study's A2C team with self-play, the agent
    indicator and RMSprop), every entry the package hands SB3 instead of a pickled one equals what
    SB3's own unpickler reads: the policy class, the slot spaces rebuilt from the metadata, the
    rollout buffer class and A2C's policy kwargs (its optimiser class)."""
    import gymnasium
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common import save_util
    from stable_baselines3.common.vec_env import DummyVecEnv

    from baselines.common.checkpoint import read_checkpoint
    from baselines.common.config import parse_sizes
    from baselines.common.sb3_runner import _algo_kwargs, sb3_custom_objects, slot_spaces

    folder, _ = files
    cases = [(os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip"), PPO, None),
             (os.path.join(STUDY, "a2c__main__s0", "checkpoints", "final.zip"), A2C, "agent_1.zip")]
    for path, algo_cls, inner in cases:
        meta = read_checkpoint(path)
        with zipfile.ZipFile(path) as archive:
            blob = archive.read(inner) if inner else None
        with zipfile.ZipFile(io.BytesIO(blob) if blob else path) as archive:
            data = archive.read("data")
        trusted = save_util.json_to_data(data.decode())  # our own files: safe to unpickle here
        obs_space, act_space = slot_spaces(meta)

        class Spaces(gymnasium.Env):
            observation_space, action_space = obs_space, act_space

        name = f"{algo_cls.__name__}Config"
        config_cls = getattr(__import__(f"baselines.{algo_cls.__name__.lower()}", fromlist=[name]), name)
        from baselines.common.config import from_dict

        config = from_dict(config_cls, meta["configs"][name])
        build = ({"net_arch": list(parse_sizes("net_arch", config.net_arch))}, _algo_kwargs(config))
        objects = sb3_custom_objects(algo_cls, data, DummyVecEnv([Spaces]), path, build=build)
        assert objects["policy_class"] is trusted["policy_class"]
        assert objects["observation_space"] == trusted["observation_space"]
        assert objects["action_space"] == trusted["action_space"]
        assert objects["rollout_buffer_class"] is trusted["rollout_buffer_class"]
        if algo_cls is A2C:
            assert objects["policy_kwargs"] == trusted["policy_kwargs"]
            assert trusted["policy_kwargs"]["optimizer_class"].__name__ == "RMSprop"
        assert set(objects) == {k for k, v in json.loads(data).items() if isinstance(v, dict) and ":serialized:" in v}


def test_a_pickled_entry_the_package_cannot_rebuild_needs_trust(files, tmp_path, capsys):
    """An SB3 zip with a pickled entry outside the ones the package replaces is refused in one line
    naming it and ``--trust-checkpoint``; with the flag SB3 reads it (a clean value, here)."""
    import cloudpickle

    folder, _ = files
    src = os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip")
    with zipfile.ZipFile(src) as archive:
        data = json.loads(archive.read("data"))
    data["custom_thing"] = {":type:": "<class 'int'>", ":serialized:": base64.b64encode(cloudpickle.dumps(3)).decode()}
    path = _rewrite(src, str(tmp_path / "custom.zip"), {"data": json.dumps(data).encode()})
    argv = ["train", "--no-progress", "--eval-episodes", "1", "--algo", "ppo", "--resume", path,
            "--total-timesteps", "10", "--runs-dir", str(tmp_path / "runs")]
    assert _cli(argv, str(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "custom_thing" in err[0] and "--trust-checkpoint" in err[0], err
    assert _cli(argv + ["--trust-checkpoint"], str(tmp_path)) == 0


def test_trust_is_never_taken_from_the_resumed_checkpoint(files, tmp_path):
    """A checkpoint whose saved RunConfig says ``trust_checkpoint: true`` does not trust itself."""
    from baselines.common.checkpoint import META, resume_configs
    from baselines.common.config import RunConfig

    folder, _ = files
    src = os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip")
    with zipfile.ZipFile(src) as archive:
        meta = json.loads(archive.read(META))
    meta["configs"]["RunConfig"]["trust_checkpoint"] = True
    path = _rewrite(src, str(tmp_path / "selftrust.zip"), {META: json.dumps(meta).encode()})
    run = RunConfig(resume=path)
    (resumed,) = resume_configs(path, [run], given=set())
    assert resumed.trust_checkpoint is False


@pytest.mark.parametrize("mutation,expected", [
    ("learner_missing", "holds no learner.pt"),
    ("learner_list", "does not hold a whole MADDPG learner"),
    ("learner_wrong_part", "unknown part"),
    ("learner_truncated", "corrupt"),
    ("meta_list", "not a checkpoint"),
    ("meta_configs_list", "not a checkpoint"),
    ("resume_list", "resume state"),
])
def test_checkpoints_with_a_missing_or_wrong_member_fail_in_one_line(files, tmp_path, capsys, mutation, expected):
    import torch

    from baselines.common.checkpoint import META, RESUME

    folder, _ = files
    src = os.path.join(folder, "trained", "maddpg", "checkpoints", "final.zip")
    with zipfile.ZipFile(src) as archive:
        learner = archive.read("learner.pt")
        meta = json.loads(archive.read(META))

    def saved(obj):
        buffer = io.BytesIO()
        torch.save(obj, buffer)
        return buffer.getvalue()

    good = torch.load(io.BytesIO(learner), weights_only=False)
    replace, drop = {
        "learner_missing": ({}, ("learner.pt",)),
        "learner_list": ({"learner.pt": saved([1, 2, 3])}, ()),
        "learner_wrong_part": ({"learner.pt": saved({**good, "state": {**good["state"], "bogus": {}}})}, ()),
        "learner_truncated": ({"learner.pt": learner[: len(learner) // 2]}, ()),
        "meta_list": ({META: b"[1, 2]"}, ()),
        "meta_configs_list": ({META: json.dumps({**meta, "configs": [1]}).encode()}, ()),
        "resume_list": ({RESUME: saved([1, 2])}, ()),
    }[mutation]
    path = _rewrite(src, str(tmp_path / "bad.zip"), replace, drop)
    command = ["train", "--no-progress", "--algo", "maddpg", "--resume", path, "--total-timesteps", "10",
               "--runs-dir", str(tmp_path / "runs")] if mutation == "resume_list" else ["evaluate", path,
                                                                                      "--episodes", "1"]
    assert _cli(command, str(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0] and "Traceback" not in err[0], err
    assert not os.path.exists(tmp_path / "runs") or not os.listdir(tmp_path / "runs")


def test_a_shipped_pretrained_file_is_checked_against_its_recorded_hash(tmp_path, monkeypatch):
    """``pretrained:<name>`` reads only a file whose SHA-256 matches ``index.json``'s record (computed
    here independently with hashlib); a changed byte is refused in one line."""
    import hashlib

    from baselines import pretrained
    from baselines.common import zoo

    with open(pretrained.INDEX) as f:
        index = json.load(f)
    for name in pretrained.names():
        with open(pretrained.path(name, check=False), "rb") as f:
            assert index[name]["sha256"] == hashlib.sha256(f.read()).hexdigest(), name
    folder = tmp_path / "pretrained"
    shutil.copytree(pretrained.FOLDER, folder)
    monkeypatch.setattr(zoo, "FOLDER", str(folder))
    monkeypatch.setattr(zoo, "INDEX", str(folder / "index.json"))
    assert pretrained.resolve("pretrained:mappo-ant-4x2") == str(folder / "mappo-ant-4x2.zip")
    with open(folder / "mappo-ant-4x2.zip", "r+b") as f:
        f.seek(100)
        byte = f.read(1)
        f.seek(100)
        f.write(bytes([byte[0] ^ 1]))
    with pytest.raises(ValueError, match="does not match its recorded SHA-256"):
        pretrained.resolve("pretrained:mappo-ant-4x2")


def test_no_module_of_the_package_unpickles():
    """No source file of the package calls ``torch.load`` without ``weights_only=True``, ``pickle.load``
    or SB3's loader outside the two guarded places (resume with custom objects, and the team loader)."""
    import re

    bad = []
    for top in ("baselines", "pz_faultyrobots", "benchmarks", "examples"):
        for dirpath, _, names in os.walk(os.path.join(ROOT, top)):
            for n in names:
                if not n.endswith(".py"):
                    continue
                path = os.path.join(dirpath, n)
                with open(path) as f:
                    text = f.read()
                for m in re.finditer(r"torch\.load\(([^)]*)\)", text):
                    if "weights_only=True" not in m.group(1):
                        bad.append(f"{path}: {m.group(0)}")
                bad += [f"{path}: {m.group(0)}" for m in re.finditer(r"\b(pickle|cloudpickle)\.loads?\(", text)]
                bad += [f"{path}: weights_only=False" for _ in re.finditer(r"weights_only\s*=\s*False", text)]
    assert not bad, bad


if __name__ == "__main__":  # the before/after count: how many crafted files ran their payload
    import tempfile

    folder = tempfile.mkdtemp()
    marker = os.path.join(folder, "MARKER")
    ran, table = [], crafted(folder)
    for name, path, algo, cmds in table:
        hit = []
        for command in cmds:
            out = tempfile.mkdtemp()
            try:
                commands(path, algo, out)[command]()
            except BaseException as error:  # noqa: BLE001
                print(f"  {name} {command}: {type(error).__name__}", file=sys.stderr)
            if os.path.exists(marker):
                hit.append(command)
                os.remove(marker)
        print(f"{name}: {'RAN under ' + ', '.join(hit) if hit else 'did not run'}")
        ran += [name] if hit else []
    print(f"crafted files that ran code: {len(ran)} of {len(table)}")


class _Allocate:
    """Unpickled, ``bytes(n)``: a file that asks for memory instead of running code."""

    def __reduce__(self):
        return (bytes, (10**12,))


def test_a_member_that_asks_for_memory_is_refused(tmp_path):
    """``bytes`` is allowed for an array's payload, never as ``bytes(n)`` (a terabyte here)."""
    import torch

    from baselines.common.checkpoint import CheckpointError, load_data

    path = tmp_path / "alloc.pt"
    torch.save({"x": _Allocate()}, path)
    with pytest.raises(CheckpointError, match="data, not code"):
        load_data(str(path), "alloc.pt")
    torch.save({"empty": __import__("numpy").zeros(0), "b": b"", "t": torch.ones(2)}, path)
    assert load_data(str(path), "ok.pt")["b"] == b""


def test_sb3s_recent_episodes_travel_as_numbers(files):
    """SB3's recent episodes (its ``rollout/ep_rew_mean``) are pickled in its zip and not read back;
    the resume state carries them as plain numbers and a resumed model gets them back."""
    import collections

    from stable_baselines3 import PPO

    from baselines.common.sb3_runner import _SB3Checkpointer

    folder, _ = files
    path = os.path.join(folder, "trained", "ppo", "checkpoints", "final.zip")
    model, fresh = PPO.load(path), PPO.load(path)
    model.ep_info_buffer = collections.deque([{"r": 1.5, "l": 20, "t": 0.25}, {"r": -2.0, "l": 7, "t": 1.0}],
                                             maxlen=100)
    state = _SB3Checkpointer(model).rng_state()
    assert state["sb3_episodes"] == [[[1.5, 20, 0.25], [-2.0, 7, 1.0]]]
    fresh.ep_info_buffer = collections.deque(maxlen=100)
    _SB3Checkpointer(fresh).set_rng_state(state)
    assert list(fresh.ep_info_buffer) == list(model.ep_info_buffer)
    assert fresh.ep_info_buffer.maxlen == 100


def test_a_bare_learner_file_of_version_0_1_still_loads_by_weights(files, tmp_path):
    """A learner saved as a bare ``torch.save`` file (version 0.1, before the zip) loads by weights
    only, into the same networks as the zip it came from; with a payload it is refused."""
    import torch

    from baselines import maddpg
    from baselines.common.checkpoint import CheckpointError

    folder, _ = files
    src = os.path.join(folder, "trained", "maddpg", "checkpoints", "final.zip")
    with zipfile.ZipFile(src) as archive:
        raw = archive.read("learner.pt")
    bare = tmp_path / "learner_v01.pt"
    bare.write_bytes(raw)  # learner.pt is itself what torch.save wrote
    loaded, reference = maddpg.MADDPG.load(str(bare)), maddpg.MADDPG.load(src)
    for a, b in zip(loaded.actor.state_dict().values(), reference.actor.state_dict().values()):
        assert torch.equal(a, b)
    bare.write_bytes(_torch_payload(str(tmp_path / "MARKER")))
    with pytest.raises(CheckpointError, match="data, not code"):
        maddpg.MADDPG.load(str(bare))
    assert not (tmp_path / "MARKER").exists()


def test_a_legacy_checkpoint_with_malformed_configs_fails_in_one_line(files, tmp_path):
    from baselines.common.checkpoint import CheckpointError, read_checkpoint

    folder, _ = files
    path = _legacy(os.path.join(folder, "trained", "maddpg", "checkpoints", "final.zip"), str(tmp_path), "unused")
    config = os.path.join(os.path.dirname(os.path.dirname(path)), "config.json")
    with open(config) as f:
        data = json.load(f)
    assert read_checkpoint(path)["format"] == 1
    data["EnvConfig"] = [1, 2]
    with open(config, "w") as f:
        json.dump(data, f)
    with pytest.raises(CheckpointError, match="configs EnvConfig are not objects"):
        read_checkpoint(path)
