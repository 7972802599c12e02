"""Archives and roots (issue 30): no archive reader or writer follows or writes a symlink, hard
link, absolute or ``..`` member, device or fifo; values read from archives are checked as the
command line's are; a root is locked while a command uses it, and a live trial's directory is never
taken for a killed attempt."""

import io
import json
import os
import signal
import stat
import subprocess
import sys
import tarfile
import threading
import time

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))

import learning  # noqa: E402
import soccer_study  # noqa: E402
from baselines import experiment as E  # noqa: E402
from baselines.common import run as RUN  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECRET = b"outside the root\n"


@pytest.fixture
def outside(tmp_path):
    """A folder outside every root, with a marker file: nothing may appear in it or change it."""
    folder = tmp_path / "outside"
    folder.mkdir()
    (folder / "secret").write_bytes(SECRET)
    return folder


def untouched(folder) -> bool:
    return sorted(os.listdir(folder)) == ["secret"] and (folder / "secret").read_bytes() == SECRET


def files_under(folder) -> list[str]:
    return sorted(os.path.relpath(os.path.join(d, f), folder) for d, _, fs in os.walk(folder) for f in fs)


# -- hostile tar members -----------------------------------------------------------------------
def make_tar(path, members):
    """``members``: ``(name, kind, data or link target)``, kind one of file, dir, symlink,
    hardlink, chr, blk, fifo."""
    with tarfile.open(path, "w:gz") as tar:
        for name, kind, value in members:
            info = tarfile.TarInfo(name)
            info.mode = 0o644
            if kind == "file":
                data = value if isinstance(value, bytes) else value.encode()
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
                continue
            info.type = {"dir": tarfile.DIRTYPE, "symlink": tarfile.SYMTYPE, "hardlink": tarfile.LNKTYPE,
                         "chr": tarfile.CHRTYPE, "blk": tarfile.BLKTYPE, "fifo": tarfile.FIFOTYPE}[kind]
            if kind in ("symlink", "hardlink"):
                info.linkname = value
            if kind in ("chr", "blk"):
                info.devmajor, info.devminor = 1, 3
            tar.addfile(info)
    return str(path)


TID = "ppo_4x2_PAPER_R2_healthy_s0_0123abcd"
RUN_NAME = "faulty_ant-v0__ppo__0__20260101-000000"


def hostile(kind: str, prefix: str, file: str, outside) -> list:
    """A hostile member of ``kind`` where a reader expects ``<prefix>/<file>``, and what follows
    it to exploit it (a file written through a symlinked folder)."""
    secret = str(outside / "secret")
    return {
        "symlink": [(f"{prefix}/{file}", "symlink", secret)],
        "symlinked_dir": [(prefix, "symlink", str(outside)), (f"{prefix}/{file}", "file", "{}")],
        "relative_symlink": [(f"{prefix}/{file}", "symlink", "../../outside/secret")],
        "hardlink": [(f"{prefix}/{file}", "hardlink", secret)],
        "absolute": [(f"{outside}/{file}", "file", "{}")],
        "dotdot": [(f"{prefix}/../../outside/{file}", "file", "{}")],
        "dotdot_first": [(f"../outside/{file}", "file", "{}")],
        "chr_device": [(f"{prefix}/{file}", "chr", None)],
        "blk_device": [(f"{prefix}/{file}", "blk", None)],
        "fifo": [(f"{prefix}/{file}", "fifo", None)],
    }[kind]


KINDS = ["symlink", "symlinked_dir", "relative_symlink", "hardlink", "absolute", "dotdot", "dotdot_first",
         "chr_device", "blk_device", "fifo"]


def _plan_json(seeds=(0,)) -> dict:
    budget = E.Budget.scaled(1200)
    p = E.plan("rewards", budget, ["ppo"], list(seeds))
    import dataclasses

    return {"experiment": "rewards", "budget": dataclasses.asdict(budget), "algos": ["ppo"], "seeds": list(seeds),
            "trials": {tid: t.to_dict() for tid, t in p["trials"].items()}, "parts": p["parts"]}


def _record(tid: str, trial: "E.Trial") -> dict:
    rollout = {"faults": [], "returns": [1.0, 2.0], "distances": [0.1, 0.2], "ctrl_costs": [0.0, 0.0],
               "paths": [[[0.0, 0.0], [0.1, 0.0]]]}
    return {"trial": trial.to_dict(), "id": tid, "run_dir": f"trials/{tid}", "attempts": [], "end_faults": [],
            "parent_faults": [], "wall_s": 1.0, "train_wall_s": 1.0, "env_steps_per_s": 100.0,
            "evaluation": {"end": rollout}}


@pytest.mark.parametrize("kind", KINDS)
def test_the_experiment_archive_refuses_every_hostile_member(kind, tmp_path, outside):
    """A hostile member refuses the whole archive in one line naming it, before anything is
    unpacked (the good plan before it is not written either); nothing appears outside."""
    good = [("rewards/plan.json", "file", json.dumps(_plan_json()))]
    path = make_tar(tmp_path / "a.tar.gz", good + hostile(kind, f"trials/{TID}", "trial.json", outside))
    root = tmp_path / "root"
    with pytest.raises(ValueError, match="member") as error:
        E.read_archive(path, str(root))
    assert "\n" not in str(error.value)
    assert not root.exists() and untouched(outside)
    # through the command: one line, exit 2, no root made
    from baselines.__main__ import main

    assert main(["experiment", "rewards", "--root", str(root), "--archive", path, "--no-report"]) == 2
    assert not root.exists() and untouched(outside)


@pytest.mark.parametrize("kind", KINDS)
def test_the_learning_benchmark_archive_refuses_every_hostile_member(kind, tmp_path, outside):
    good = [(f"{RUN_NAME}/summary.txt", "file", "ok")]
    path = make_tar(tmp_path / "a.tar.gz", good + hostile(kind, RUN_NAME, "config.json", outside))
    out = tmp_path / "runs"
    with pytest.raises(ValueError, match="member"):
        learning.read_archive(path, str(out))
    assert not out.exists() and untouched(outside)
    with pytest.raises(ValueError, match="member"):  # the benchmark refuses it before it makes --out
        learning.main(["--out", str(out), "--archive", path, "--results-dir", ""])
    assert not out.exists() and untouched(outside)


def test_a_symlink_planted_in_the_root_is_never_written_through(tmp_path, outside):
    """The members are good; the root already holds a symlink where a trial directory goes."""
    trial = E.Trial("ppo", 0, 1200)
    path = make_tar(tmp_path / "a.tar.gz", [(f"trials/{trial.id}/trial.json", "file", json.dumps(_record(trial.id, trial)))])
    root = tmp_path / "root"
    (root / "trials").mkdir(parents=True)
    os.symlink(outside, root / "trials" / trial.id)
    assert E.read_archive(path, str(root)) == 0  # it is there (as a link): kept, not written into
    os.remove(root / "trials" / trial.id)
    os.symlink(outside, root / "trials2")
    os.rmdir(root / "trials")
    os.rename(root / "trials2", root / "trials")  # now `trials` itself is a link outside
    with pytest.raises(ValueError, match="symlink"):
        E.read_archive(path, str(root))
    assert untouched(outside)


def test_good_archives_still_unpack(tmp_path):
    trial = E.Trial("ppo", 0, 1200)
    plan = _plan_json()
    path = make_tar(tmp_path / "a.tar.gz", [
        ("rewards/plan.json", "file", json.dumps(plan)), ("trials", "dir", None),
        (f"trials/{trial.id}/trial.json", "file", json.dumps(_record(trial.id, trial))),
        (f"trials/{trial.id}.part1/config.json", "file", json.dumps({"resumed_from": ""})),
        ("README", "file", "not the package's: left in the archive")])
    root = tmp_path / "root"
    assert E.read_archive(path, str(root)) == 1
    assert files_under(root) == ["rewards/plan.json", f"trials/{trial.id}.part1/config.json",
                                 f"trials/{trial.id}/trial.json"]
    assert all(stat.S_ISREG(os.lstat(root / f).st_mode) for f in files_under(root))


# -- values read from archives ---------------------------------------------------------------------
def _bad_plan(change):
    plan = _plan_json()
    change(plan)
    return plan


def _first_trial(plan):
    return next(iter(plan["trials"].values()))


BAD_PLANS = {
    "seed escaping the root": lambda p: p.update(seeds=["/../../x"]),
    "negative seed": lambda p: p.update(seeds=[-1]),
    "bool seed": lambda p: p.update(seeds=[True]),
    "unknown algo": lambda p: p.update(algos=["dqn"]),
    "trial id with a path": lambda p: p.update(trials={"../../x": _first_trial(p)}),
    "trial seed a path": lambda p: _first_trial(p).update(seed="/../../x"),
    "trial steps negative": lambda p: _first_trial(p).update(steps=-5),
    "trial algo unknown": lambda p: _first_trial(p).update(algo="dqn"),
    "trial fault with a path": lambda p: _first_trial(p).update(faults=["step=0:dead(../../x)/y"]),
    "trial parent a path": lambda p: _first_trial(p).update(parent="../x", parent_checkpoint="final"),
    "trial unknown field": lambda p: _first_trial(p).update(command="rm -rf /"),
    "part seed": lambda p: p["parts"][0].update(seed="0; x"),
    "part of no trial": lambda p: p["parts"][0].update(trial="elsewhere"),
    "budget steps": lambda p: p["budget"].update(steps="60000"),
    "another experiment": lambda p: p.update(experiment="../x"),
}


@pytest.mark.parametrize("case", sorted(BAD_PLANS))
def test_a_bad_plan_value_refuses_the_archive_before_any_work(case, tmp_path):
    path = make_tar(tmp_path / "a.tar.gz", [("rewards/plan.json", "file", json.dumps(_bad_plan(BAD_PLANS[case])))])
    root = tmp_path / "root"
    with pytest.raises(ValueError, match="rewards/plan.json") as error:
        E.read_archive(path, str(root))
    assert "\n" not in str(error.value) and not root.exists()


def test_a_bad_plan_already_in_the_root_is_refused_before_any_work(tmp_path, monkeypatch):
    ran = []
    monkeypatch.setattr(E, "run_trials", lambda *a, **k: ran.append(1) or {})
    (tmp_path / "rewards").mkdir()
    (tmp_path / "rewards" / "plan.json").write_text(json.dumps(_bad_plan(BAD_PLANS["seed escaping the root"])))
    with pytest.raises(ValueError, match="seeds must be an integer >= 0, got '/../../x'"):
        E.run_experiments(["rewards"], E.Budget.scaled(1200), ["ppo"], [0], str(tmp_path))
    assert not ran and sorted(os.listdir(tmp_path)) == [".lock", "rewards"]
    assert not os.path.exists(os.path.join(os.path.dirname(str(tmp_path)), "x"))


BAD_RECORDS = {
    "run_dir outside": lambda r: r.update(run_dir="../../etc"),
    "id not its directory": lambda r: r.update(id="other"),
    "attempt outside": lambda r: r.update(attempts=["../../x.part1"]),
    "end fault a path": lambda r: r.update(end_faults=["/etc/passwd"]),
    "wall time negative": lambda r: r.update(wall_s=-1),
    "returns not numbers": lambda r: r["evaluation"]["end"].update(returns=["x"]),
    "trial seed": lambda r: r["trial"].update(seed=-3),
}


@pytest.mark.parametrize("case", sorted(BAD_RECORDS))
def test_a_bad_trial_record_refuses_the_archive(case, tmp_path):
    trial = E.Trial("ppo", 0, 1200)
    record = _record(trial.id, trial)
    BAD_RECORDS[case](record)
    path = make_tar(tmp_path / "a.tar.gz", [(f"trials/{trial.id}/trial.json", "file", json.dumps(record))])
    with pytest.raises(ValueError, match="trial.json"):
        E.read_archive(path, str(tmp_path / "root"))
    assert not (tmp_path / "root").exists()


@pytest.mark.parametrize("config", [{"resumed_from": "/x/../../checkpoints/a.zip"},
                                    {"resumed_from": "/x/a b/checkpoints/a.zip"},
                                    {"resumed_from": "a/checkpoints/a.zip", "resumed_counters": {"env_step": -1}},
                                    {"resumed_from": 3}, [1, 2]])
def test_a_bad_run_config_refuses_the_archive(config, tmp_path):
    path = make_tar(tmp_path / "a.tar.gz", [(f"trials/{TID}.part1/config.json", "file", json.dumps(config))])
    with pytest.raises(ValueError, match="config.json"):
        E.read_archive(path, str(tmp_path / "root"))


def test_an_archived_resume_path_is_relocated_under_the_root(tmp_path):
    """A run config names the checkpoint it resumed by its path on the machine that wrote it:
    unpacked, it names the same trial directory under this root, never a path outside it."""
    config = {"resumed_from": f"/etc/elsewhere/{TID}.part1/checkpoints/step_400.zip", "resumed_counters": {"env_step": 400}}
    path = make_tar(tmp_path / "a.tar.gz", [(f"trials/{TID}/config.json", "file", json.dumps(config))])
    root = tmp_path / "root"
    E.read_archive(path, str(root))
    unpacked = json.loads((root / "trials" / TID / "config.json").read_text())
    assert unpacked["resumed_from"] == str(root / "trials" / f"{TID}.part1" / "checkpoints" / "step_400.zip")
    assert unpacked["resumed_counters"] == {"env_step": 400}


# -- bad --archive and --root: one line, exit 2, nothing made ------------------------------------
def _bad_archive(tmp_path, kind):
    path = tmp_path / "archive.tar.gz"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "not a tar":
        path.write_text("hello, I am a text file\n")
    elif kind == "corrupt":
        good = make_tar(tmp_path / "good.tar.gz", [("rewards/plan.json", "file", json.dumps(_plan_json()))])
        data = open(good, "rb").read()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "garbage gzip":
        path.write_bytes(b"\x1f\x8b\x08\x00" + os.urandom(200))
    elif kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "symlink":
        os.symlink(tmp_path / "elsewhere.tar.gz", path)
    return str(path)


@pytest.mark.parametrize("kind", ["empty", "not a tar", "corrupt", "garbage gzip", "directory", "fifo", "symlink"])
def test_a_bad_archive_is_one_line_and_exit_2_before_any_work(kind, tmp_path, capsys):
    from baselines.__main__ import main

    archive = _bad_archive(tmp_path, kind)
    root = tmp_path / "root"
    assert main(["experiment", "rewards", "--algos", "ppo", "--root", str(root), "--archive", archive]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: --archive") and "Traceback" not in err, err
    assert not root.exists()


@pytest.mark.parametrize("where", ["the root", "a folder above it"])
def test_a_root_naming_a_file_is_one_line_and_exit_2(where, tmp_path, capsys):
    from baselines.__main__ import main

    (tmp_path / "file").write_text("x")
    root = tmp_path / "file" if where == "the root" else tmp_path / "file" / "root"
    assert main(["experiment", "rewards", "--algos", "ppo", "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--root" in err and "must be a directory" in err, err
    assert sorted(os.listdir(tmp_path)) == ["file"]


# -- writers ---------------------------------------------------------------------------------------
def _done_root(root):
    trial = E.Trial("ppo", 0, 1200)
    folder = root / "trials" / trial.id
    folder.mkdir(parents=True)
    (folder / "trial.json").write_text(json.dumps(_record(trial.id, trial)))
    (folder / "config.json").write_text("{}")
    return folder


@pytest.mark.parametrize("kind", ["symlinked file", "symlinked trial directory", "fifo"])
def test_the_experiment_archive_writer_refuses_links_and_special_files(kind, tmp_path, outside):
    root = tmp_path / "root"
    folder = _done_root(root)
    if kind == "symlinked file":
        os.symlink(outside / "secret", folder / "summary.txt")
    elif kind == "symlinked trial directory":
        os.rename(folder, outside / "trial")
        os.symlink(outside / "trial", folder)
    else:
        os.mkfifo(folder / "episodes.csv")  # never opened: the writer would hang on it
    archive = tmp_path / "a.tar.gz"
    with pytest.raises(ValueError, match="symlink|fifo") as error:
        E.write_archive(str(root), str(archive))
    assert "\n" not in str(error.value)
    assert not archive.exists() and not [n for n in os.listdir(tmp_path) if n.endswith(".tmp")]


def test_the_learning_archive_writer_refuses_a_symlinked_run(tmp_path, outside):
    out = tmp_path / "runs"
    (outside / "run").mkdir()
    (outside / "run" / "summary.txt").write_text("x")
    out.mkdir()
    os.symlink(outside / "run", out / RUN_NAME)
    with pytest.raises(ValueError, match="symlink"):
        learning.write_archive(str(tmp_path / "a.tar.gz"), str(out))
    assert not (tmp_path / "a.tar.gz").exists()


def test_write_tar_names_and_an_archive_path_that_is_a_directory(tmp_path):
    (tmp_path / "f").write_text("x")
    for name in ("/abs", "../up", "a/../b", "a//b"):
        with pytest.raises(ValueError, match="member"):
            RUN.write_tar(str(tmp_path / "a.tar.gz"), [(str(tmp_path / "f"), name)])
    with pytest.raises(ValueError, match="is a directory"):
        RUN.check_output_file(str(tmp_path), "--archive")


# -- the soccer study's directory archive ----------------------------------------------------------
SOCCER_RUN = "ppo__main__s0"


def _archived_run(folder):
    (folder / "checkpoints").mkdir(parents=True)
    (folder / "study.json").write_text(json.dumps({"configs": {}, "wall_s": 1.0, "attempts": [],
                                                   "continued_from": None}))
    (folder / "config.json").write_text("{}")
    (folder / "summary.txt").write_text("wall time: 1.0 s")
    (folder / "evaluations.csv").write_text("env_step\n")
    (folder / "checkpoints" / "final.zip").write_bytes(b"PK")
    return folder


@pytest.mark.parametrize("kind", ["symlinked file", "symlinked checkpoint", "symlinked dir", "symlinked run",
                                  "fifo", "bad record", "bad name"])
def test_the_soccer_archive_refuses_links_and_bad_runs_on_reading(kind, tmp_path, outside):
    archive, out = tmp_path / "archive", tmp_path / "out"
    run = _archived_run(archive / SOCCER_RUN)
    _archived_run(archive / "a2c__main__s0")  # a good run beside it is not copied either
    (outside / "final.zip").write_bytes(b"not yours")
    if kind == "symlinked file":
        os.remove(run / "summary.txt")
        os.symlink(outside / "secret", run / "summary.txt")
    elif kind == "symlinked checkpoint":
        os.remove(run / "checkpoints" / "final.zip")
        os.symlink(outside / "final.zip", run / "checkpoints" / "final.zip")
    elif kind == "symlinked dir":
        for name in os.listdir(run / "checkpoints"):
            os.remove(run / "checkpoints" / name)
        os.rmdir(run / "checkpoints")
        os.symlink(outside, run / "checkpoints")
    elif kind == "symlinked run":
        os.rename(run, outside / SOCCER_RUN)
        os.symlink(outside / SOCCER_RUN, run)
    elif kind == "fifo":
        os.mkfifo(run / "episodes.csv")
    elif kind == "bad record":
        (run / "study.json").write_text(json.dumps({"configs": {}, "wall_s": -1}))
    else:
        os.rename(run, archive / "ppo__main__s0 and more")
    with pytest.raises(ValueError) as error:
        soccer_study.restore_archive(str(archive), str(out))
    message = str(error.value)
    assert "\n" not in message and ("symlink" in message or "fifo" in message or "study" in message
                                    or "run's name" in message), message
    assert not out.exists() or os.listdir(out) == []
    # the study refuses it before it makes --out
    with pytest.raises(ValueError):
        soccer_study.main(["--archive", str(archive), "--out", str(out), "--learners", "ppo", "--train-only"])
    assert not out.exists()
    assert sorted(os.listdir(outside))[:1] == ["final.zip"] and (outside / "secret").read_bytes() == SECRET


def test_the_soccer_archive_copies_good_runs_as_real_files(tmp_path):
    archive, out = tmp_path / "archive", tmp_path / "out"
    _archived_run(archive / SOCCER_RUN)
    (archive / "ppo__main__s1.tmp").mkdir()  # an unfinished copy: skipped
    (archive / "README").write_text("a plain file is not a run")
    assert soccer_study.restore_archive(str(archive), str(out)) == 1
    assert files_under(out) == [f"{SOCCER_RUN}/{f}" for f in ("checkpoints/final.zip", "config.json",
                                                             "evaluations.csv", "study.json", "summary.txt")]


@pytest.mark.parametrize("kind", ["symlinked file", "symlinked checkpoint", "symlinked target", "symlinked tmp"])
def test_the_soccer_archive_refuses_links_on_writing(kind, tmp_path, outside):
    archive, runs = tmp_path / "archive", tmp_path / "runs"
    run = _archived_run(runs / SOCCER_RUN)
    archive.mkdir()
    if kind == "symlinked file":
        os.remove(run / "summary.txt")
        os.symlink(outside / "secret", run / "summary.txt")
    elif kind == "symlinked checkpoint":
        os.remove(run / "checkpoints" / "final.zip")
        os.symlink(outside / "secret", run / "checkpoints" / "final.zip")
    elif kind == "symlinked target":
        os.symlink(outside, archive / SOCCER_RUN)
    else:
        os.symlink(outside, archive / f"{SOCCER_RUN}.tmp")
    with pytest.raises(ValueError, match="symlink"):
        soccer_study.archive_run(str(run), str(archive))
    assert untouched(outside)
    assert [n for n in os.listdir(archive) if not os.path.islink(archive / n)] == []


# -- locks -----------------------------------------------------------------------------------------
def _wait_held(proc):
    line = proc.stdout.readline()
    assert line.strip() == "held", line + proc.stdout.read()


WAIT_FOR_RELEASE = "    while not os.path.exists(sys.argv[-1]): time.sleep(0.05)\n"


def test_a_live_trials_directory_is_never_taken_for_a_killed_attempt(tmp_path):
    """Another process trains the trial (holds its lock; its directory has no trial.json yet):
    train_trial neither renames nor removes it; without waiting it says so in one line, waiting
    it returns the other's record once it finishes, without training."""
    root = tmp_path / "root"
    trial = E.Trial("ppo", 0, 1200)
    release = tmp_path / "release"
    code = (f"root, tid = {str(root)!r}, {trial.id!r}\n"
            "with E.trial_lock(root, tid):\n"
            "    os.makedirs(os.path.join(root, 'trials', tid, 'checkpoints'))\n"
            "    open(os.path.join(root, 'trials', tid, 'config.json'), 'w').write('{}')\n"
            "    print('held', flush=True)\n" + WAIT_FOR_RELEASE +
            "    open(os.path.join(root, 'trials', tid, 'trial.json'), 'w').write('{\"by\": %d}' % os.getpid())\n")
    proc = subprocess.Popen([sys.executable, "-c", "import os, sys, time\nfrom baselines import experiment as E\n" + code,
                             str(release)], cwd=REPO, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        _wait_held(proc)
        with pytest.raises(RUN.InUse, match=f"trial {trial.id} is in use by process {proc.pid}"):
            E.train_trial(trial, str(root), wait=False)
        assert sorted(os.listdir(root / "trials")) == [trial.id]  # not renamed to .part1, not removed
        # a continuation of it whose checkpoint is missing would reopen it: not while it is live
        (root / "trials" / trial.id / "trial.json").write_text("{}")
        child = E.Trial("ppo", 0, 400, faults=("step=800:dead(leg_1)",), parent=trial.id, parent_checkpoint="step_800")
        with pytest.raises(RUN.InUse):
            E._reopen_archived_parents(str(root), {trial.id: trial, child.id: child})
        os.remove(root / "trials" / trial.id / "trial.json")
        assert os.path.isdir(root / "trials" / trial.id)

        result = {}
        waiter = threading.Thread(target=lambda: result.update(E.train_trial(trial, str(root), wait=True)))
        waiter.start()
        time.sleep(0.5)
        assert waiter.is_alive()  # it waits for the live one
        release.write_text("")
        waiter.join(60)
        assert result == {"by": proc.pid}  # the other's record: nothing trained twice
        assert sorted(os.listdir(root / "trials")) == [trial.id]
    finally:
        release.write_text("")
        proc.wait(30)


def test_a_locked_root_refuses_another_command_or_waits_for_it(tmp_path, monkeypatch):
    root = tmp_path / "root"
    root.mkdir()
    release = tmp_path / "release"
    code = (f"with E.lock_root({str(root)!r}):\n    print('held', flush=True)\n" + WAIT_FOR_RELEASE)
    proc = subprocess.Popen([sys.executable, "-c", "import os, sys, time\nfrom baselines import experiment as E\n" + code,
                             str(release)], cwd=REPO, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    ran = []
    monkeypatch.setattr(E, "run_trials", lambda trials, *a, **k: ran.append(len(trials)) or {})
    try:
        _wait_held(proc)
        budget = E.Budget.scaled(1200)
        with pytest.raises(RUN.InUse, match=f"--root {root} is in use by process {proc.pid}.*--wait"):
            E.run_experiments(["rewards"], budget, ["ppo"], [0], str(root))
        assert not ran and sorted(os.listdir(root)) == [".lock"]  # nothing written: no plan
        # the report's reader takes no lock: it reads a root that another command holds
        from baselines import report as R

        (root / "rewards").mkdir()
        (root / "rewards" / "plan.json").write_text(json.dumps(_plan_json()))
        assert len(R.Experiment(str(root / "rewards")).missing) == 2
        os.remove(root / "rewards" / "plan.json")
        os.rmdir(root / "rewards")
        out = io.StringIO()
        threading.Timer(0.5, lambda: release.write_text("")).start()
        start = time.time()
        E.run_experiments(["rewards"], budget, ["ppo"], [0], str(root), out=out, wait=True)
        assert time.time() - start >= 0.4 and ran == [2]
        assert f"in use by process {proc.pid}; waiting" in out.getvalue()
        # the lock nests in the process that holds it, and is free again after
        with E.lock_root(str(root)):
            with E.lock_root(str(root)):
                assert not RUN.lock_is_free(str(root / ".lock"))
        assert RUN.lock_is_free(str(root / ".lock"))
    finally:
        release.write_text("")
        proc.wait(30)


def _cli(log, *args):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_DEDUP_LOGS": "0"}
    return subprocess.Popen([sys.executable, "-m", "baselines", *args], cwd=REPO, env=env, text=True,
                            stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True)


def test_two_commands_on_one_root(tmp_path):
    """A real experiment runs; a second command on its root is refused (exit 2, one line naming
    the first's pid); a third with --wait waits for it, then finds every trial done. Nothing is
    lost or trained twice, no stray directory is left, and the Ray worker held each trial's lock."""
    pytest.importorskip("ray", reason="the experiments extra (ray[tune]) is not installed")
    root = tmp_path / "root"
    args = ("experiment", "rewards", "--algos", "ppo", "--seeds", "0", "--steps", "1200", "--root", str(root),
            "--jobs", "1", "--no-report")
    first = _cli(tmp_path / "first.log", *args)
    third = None
    try:
        lock = root / ".lock"
        deadline = time.time() + 60
        while time.time() < deadline and not (lock.exists() and lock.read_text().strip() == str(first.pid)):
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            time.sleep(0.05)
        second = subprocess.run([sys.executable, "-m", "baselines", *args], cwd=REPO, capture_output=True, text=True,
                                timeout=120)
        assert first.poll() is None, "the first finished before the second was refused: no overlap was tested"
        lines = [line for line in (second.stdout + second.stderr).splitlines() if line.strip()]
        assert second.returncode == 2 and len(lines) == 1, lines
        assert f"is in use by process {first.pid}" in lines[0] and "--wait" in lines[0]
        third = _cli(tmp_path / "third.log", *args, "--wait")
        held_seen = False
        while first.poll() is None:  # (the first lets go of the root before its process ends: Ray shuts down)
            locks = root / ".locks"
            if not held_seen and locks.is_dir():
                held_seen = any(not RUN.lock_is_free(str(locks / n)) for n in os.listdir(locks))
            if third.poll() is not None:  # it ended only once the first had done every trial
                assert len([n for n in os.listdir(root / "trials") if (root / "trials" / n / "trial.json").exists()]) == 2
            time.sleep(0.1)
        assert first.returncode == 0, (tmp_path / "first.log").read_text()
        stamps = {n: os.stat(root / "trials" / n / "trial.json").st_mtime_ns for n in os.listdir(root / "trials")}
        third.wait(timeout=120)
        out_third = (tmp_path / "third.log").read_text()
        assert third.returncode == 0, out_third
        assert f"in use by process {first.pid}; waiting" in out_third and "2 done, 0 to run" in out_third, out_third
        assert len(stamps) == 2  # the two trials, nothing else: no <id>_1, no .part<k>
        assert {n: os.stat(root / "trials" / n / "trial.json").st_mtime_ns for n in os.listdir(root / "trials")} == stamps
        assert held_seen, "no trial lock was ever seen held while the experiment trained"
    finally:  # a failure leaves no experiment running
        for proc in (first, third):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
