"""The run directory: ``runs/<env>__<algo>__<seed>__<time>/`` and everything written into it.

* ``config.json`` — the configuration in force (written once, at the start);
* ``episodes.csv`` — one row per finished episode of an env copy: env step and slot step at its
  end, episode number, copy, return (mean over the learner's slots), length, whether a fault was
  active, the trainer faults in force, wall time; for soccer twos also the blue (learner) team's
  per-role returns, the purple team's return (when its players are slots too), goals for and
  against and the result (+1 / 0 / −1) from blue's view;
* ``evaluations.csv`` — one row per evaluation and fault condition (soccer: with win rate and goals);
* ``trainer_faults.csv`` — one row per trainer fault fired, at the env step it fired;
* TensorBoard event files: ``charts/`` (every episode), ``eval/``, and the learner's ``train/``
  (and SB3's ``rollout/``, ``time/``), all against env steps;
* ``checkpoints/`` — checkpoints, each one self-contained zip (model, configs, counters, random
  states: :mod:`baselines.common.checkpoint`) written to a temporary file, then renamed;
* ``learning_curve.png`` and ``summary.txt`` at the end (the summary also when a run fails).

Nothing is overwritten: a name that exists gets a numbered suffix. A run that fails before its
first step (on its config, its env or its resume) leaves no directory.

Also here, for the commands that carry runs between machines: archives (:func:`write_tar`,
:func:`read_tar`, :func:`copy_tree`) that hold regular files only, under safe relative names —
never a symlink, hard link, device, fifo, absolute or ``..`` member, on writing or on reading —
and :func:`file_lock`, the exclusive lock a command holds on a folder it writes.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import time

EPISODE_COLUMNS = ("env_step", "slot_step", "episode", "copy", "return", "length", "fault_active", "trainer_faults",
                   "time")
#: Soccer twos' reward terms (``info``), each an episode column: the mean over the learner's players.
REWARD_TERMS = ("reward_goal", "reward_existential", "reward_ball_seen", "reward_face_ball", "reward_ball_to_goal",
                "reward_approach_ball", "reward_behind_ball", "reward_guard_goal")
TEAM_COLUMNS = ("return_striker", "return_goalie", "return_purple", "goals_for", "goals_against", "result") + REWARD_TERMS
EVAL_COLUMNS = ("env_step", "episode", "condition", "mean_return", "std_return", "episodes", "returns")
FAULT_COLUMNS = ("env_step", "episode", "fault")


def make_run_dir(runs_dir: str, env_id: str, algo: str, seed: int, name: str = "") -> str:
    """Create and return a new run directory inside ``runs_dir``, with a numbered suffix if the
    name is taken — atomically: two runs started at once get two directories."""
    base = name or re.sub(r"[^A-Za-z0-9._\-]", "_", f"{env_id}__{algo}__{seed}__{time.strftime('%Y%m%d-%H%M%S')}")
    if os.path.basename(base) != base or base in (".", ".."):
        raise ValueError(f"run name must be one directory name inside runs_dir, got {base!r}")
    os.makedirs(runs_dir, exist_ok=True)
    path, suffix = os.path.join(runs_dir, base), 1
    while True:
        try:
            os.mkdir(path)  # fails if it exists: the check and the creation are one step
            break
        except FileExistsError:
            path, suffix = os.path.join(runs_dir, f"{base}_{suffix}"), suffix + 1
    os.mkdir(os.path.join(path, "checkpoints"))
    return path


def write_json(path: str, data) -> None:
    """Write JSON atomically."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, default=str)
    os.replace(tmp, path)


#: one path component of an archive member, a run or a trial name: a letter or digit first, then
#: letters, digits and ``. _ + -`` (no separator, never ``.`` or ``..``)
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+\-]*")


def check_name(name, what: str = "name") -> str:
    """``name`` if it is one safe path component (:data:`SAFE_NAME`), else a ``ValueError``."""
    if not isinstance(name, str) or not SAFE_NAME.fullmatch(name) or len(name) > 255:
        raise ValueError(f"{what} must be one file name of letters, digits and . _ + - (starting with a letter or "
                         f"digit), got {name!r}")
    return name


def file_kind(mode: int) -> str:
    """What a file of ``mode`` (``st_mode``) is, in words."""
    import stat

    for test, word in ((stat.S_ISLNK, "a symlink"), (stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a fifo"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def check_regular(path: str, root: str | None = None) -> os.stat_result:
    """The ``lstat`` of ``path`` if it is a regular file (not a symlink, device, fifo or socket) and,
    with ``root``, lies inside ``root`` through directories that are not symlinks; else a
    ``ValueError`` naming it."""
    import stat

    if root is not None:
        rel = os.path.relpath(os.path.abspath(path), os.path.abspath(root))
        parts = rel.split(os.sep)
        if os.path.isabs(rel) or ".." in parts:
            raise ValueError(f"{path} lies outside {root}")
        here = os.path.abspath(root)
        for part in parts[:-1]:
            here = os.path.join(here, part)
            mode = os.lstat(here).st_mode
            if not stat.S_ISDIR(mode):
                raise ValueError(f"{here} is {file_kind(mode)}; an archive holds regular files in real directories only")
    st = os.lstat(path)
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path} is {file_kind(st.st_mode)}; an archive holds regular files only")
    return st


def open_nofollow(path: str):
    """``path`` opened for reading in binary, refusing a symlink (also one swapped in since it was
    checked) and anything but a regular file."""
    import stat

    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError as error:
        if os.path.islink(path):
            raise ValueError(f"{path} is a symlink; an archive holds regular files only") from None
        raise error
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise ValueError(f"{path} is {file_kind(mode)}; an archive holds regular files only")
    return os.fdopen(fd, "rb")


def check_member_name(name: str, archive: str = "the archive") -> list[str]:
    """The parts of archive member ``name``: a relative path of safe parts (no absolute path, no
    ``..``, no empty part); else a ``ValueError`` naming the member."""
    parts = name.split("/")
    if name.startswith("/") or os.path.isabs(name):
        raise ValueError(f"{archive}: member {name!r} is an absolute path; members are paths inside the archive")
    if any(p in ("", ".", "..") for p in parts):
        raise ValueError(f"{archive}: member {name!r} has an empty, '.' or '..' part; members are paths inside "
                         "the archive")
    return parts


def check_output_file(path: str, what: str) -> None:
    """A file this package will (re)write at ``path`` (an archive): refused in one line if ``path``
    is a directory or anything but a regular file, or if its folder cannot be made
    (:func:`~baselines.common.config.check_output_dir`)."""
    import stat

    from baselines.common.config import check_output_dir

    if os.path.lexists(path):
        mode = os.lstat(path).st_mode
        if not stat.S_ISREG(mode):
            raise ValueError(f"{what} {path} is {file_kind(mode)}; it must be a .tar.gz file (or a path to create one)")
    check_output_dir(what, os.path.dirname(os.path.abspath(path)))


@contextlib.contextmanager
def replacing(target: str, prefix: str):
    """A binary file, written beside ``target`` under a temporary name, that replaces ``target``
    (mode 0644) once the block finishes; removed, and ``target`` untouched, if the block fails."""
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=os.path.dirname(os.path.abspath(target)))
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def write_tar(path: str, files, root: str | None = None) -> None:
    """Write the ``.tar.gz`` ``path`` atomically from ``(file, name in the archive)`` pairs; files
    that do not exist are left out. Only regular files go in, as regular members with safe relative
    names (:func:`check_member_name`): a symlink, device, fifo or socket among ``files`` (or, with
    ``root``, a symlinked folder between ``root`` and a file) is refused in one line, before the
    archive is touched."""
    import tarfile

    chosen = []
    for file, name in files:
        check_member_name(name, path)
        if not os.path.lexists(file):
            continue
        check_regular(file, root)
        chosen.append((file, name))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with replacing(path, os.path.basename(path) + ".") as raw, tarfile.open(fileobj=raw, mode="w:gz") as archive:
        for file, name in chosen:
            with open_nofollow(file) as f:
                st = os.fstat(f.fileno())
                info = tarfile.TarInfo(name)
                info.size, info.mtime, info.mode = st.st_size, int(st.st_mtime), 0o644
                archive.addfile(info, f)


def read_tar(path: str, what: str = "--archive"):
    """Open the archive ``path`` and check every member before anything is read from it:
    ``(tarfile, {name parts: member})`` of its regular files. A member that is a symlink, a hard
    link, a device, a fifo or of an unknown type, or whose name is absolute or has a ``..`` part,
    refuses the whole archive in one line naming it; so does a file that is not a readable tar
    archive (corrupt, empty, a directory). Directory members (with safe names) are skipped. The
    caller closes the tarfile."""
    import tarfile
    import zlib

    if os.path.isdir(path):
        raise ValueError(f"{what} {path} is a directory; it must be a .tar.gz file this package wrote")
    if not os.path.isfile(path):
        raise ValueError(f"{what} {path} is not a regular file; it must be a .tar.gz file this package wrote")
    try:
        archive = tarfile.open(path, "r:gz")
        members = archive.getmembers()
    except (tarfile.TarError, EOFError, zlib.error, OSError, UnicodeError) as error:
        raise ValueError(f"{what} {path} is not a readable .tar.gz archive ({error})") from None
    files = {}
    try:
        for member in members:
            name = member.name[2:] if member.name.startswith("./") else member.name
            if name in ("", ".") and member.isdir():
                continue
            parts = check_member_name(name, path)
            if member.isreg():
                if tuple(parts) in files:
                    raise ValueError(f"{path}: member {name!r} appears twice")
                files[tuple(parts)] = member
                continue
            if member.isdir():
                continue
            kind = ("a symlink" if member.issym() else "a hard link" if member.islnk() else
                    "a character device" if member.ischr() else "a block device" if member.isblk() else
                    "a fifo" if member.isfifo() else f"of type {member.type!r}")
            raise ValueError(f"{path}: member {name!r} is {kind}; an archive of this package holds regular files only")
    except BaseException:
        archive.close()
        raise
    return archive, files


def read_member(archive, member, limit: int = 1 << 30) -> bytes:
    """The bytes of regular ``member`` (at most ``limit``: a larger one is refused)."""
    if member.size > limit:
        raise ValueError(f"member {member.name!r} holds {member.size} bytes, more than the {limit} an archive "
                         "member of this package may")
    with archive.extractfile(member) as f:
        return f.read()


def read_json_member(archive, member, path: str):
    """Member ``member`` of ``path`` read as JSON; a ``ValueError`` naming it if it is not."""
    try:
        return json.loads(read_member(archive, member, 64 << 20))
    except (ValueError, UnicodeError) as error:
        raise ValueError(f"{path}: member {member.name!r} is not JSON ({error})") from None


def makedirs_inside(root: str, parts) -> str:
    """``root/parts...`` as a directory, creating what is missing (``root`` too); a part that exists
    as a symlink or anything but a directory is refused in one line (nothing is written through it)."""
    import stat

    here = os.path.abspath(root)
    os.makedirs(here, exist_ok=True)
    for part in parts:
        here = os.path.join(here, part)
        try:
            os.mkdir(here)
        except FileExistsError:
            mode = os.lstat(here).st_mode
            if not stat.S_ISDIR(mode):
                raise ValueError(f"{here} is {file_kind(mode)}; nothing is written through it") from None
    return here


def write_file_inside(root: str, parts, data: bytes) -> str:
    """Write ``data`` to ``root/parts...`` (atomically; folders through :func:`makedirs_inside`); an
    existing file of that name is replaced, a symlink there replaced, never followed."""
    folder = makedirs_inside(root, parts[:-1])
    target = os.path.join(folder, parts[-1])
    if os.path.isdir(target) and not os.path.islink(target):
        raise ValueError(f"{target} is a directory; an archived file cannot replace it")
    with replacing(target, f".{parts[-1]}.") as f:
        f.write(data)
    return target


def check_tree(src: str) -> list[tuple[str, bool]]:
    """The entries of directory ``src``, ``(path relative to src, is a directory)``, walked without
    following symlinks: a symlink (to a file or a directory), a device, a fifo or a socket anywhere
    in it is refused in one line naming it."""
    import stat

    mode = os.lstat(src).st_mode
    if not stat.S_ISDIR(mode):
        raise ValueError(f"{src} is {file_kind(mode)}; expected a directory of regular files")
    out = []

    def walk(folder: str, rel: str) -> None:
        with os.scandir(folder) as entries:
            for entry in sorted(entries, key=lambda e: e.name):
                path, name = entry.path, os.path.join(rel, entry.name) if rel else entry.name
                mode = os.lstat(path).st_mode
                if stat.S_ISDIR(mode):
                    out.append((name, True))
                    walk(path, name)
                elif stat.S_ISREG(mode):
                    out.append((name, False))
                else:
                    raise ValueError(f"{path} is {file_kind(mode)}; an archived run holds regular files and folders only")

    walk(src, "")
    return out


def copy_tree(src: str, dst: str) -> None:
    """Copy directory ``src`` to ``dst`` (which must not exist) like ``shutil.copytree`` but never
    following a symlink: anything in ``src`` but regular files and folders (:func:`check_tree`) is
    refused before anything is copied, and files are opened without following links."""
    import shutil

    entries = check_tree(src)
    if os.path.lexists(dst):
        raise ValueError(f"{dst} exists; a copy goes to a new directory")
    os.makedirs(os.path.dirname(os.path.abspath(dst)), exist_ok=True)
    os.mkdir(dst)
    try:
        for rel, is_dir in entries:
            target = os.path.join(dst, rel)
            if is_dir:
                os.mkdir(target)
                continue
            with open_nofollow(os.path.join(src, rel)) as f:
                st = os.fstat(f.fileno())
                fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
                with os.fdopen(fd, "wb") as out:
                    shutil.copyfileobj(f, out)
            os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    except BaseException:
        shutil.rmtree(dst, ignore_errors=True)
        raise


class InUse(ValueError):
    """A root (or a trial) that another live process holds: one line."""


_HELD: dict = {}  # lock file -> (pid, depth) of the locks this process holds


@contextlib.contextmanager
def file_lock(path: str, what: str, wait: bool = False, on_wait=None, hint: str = ""):
    """Hold an exclusive ``flock`` on ``path`` (created if missing) while the block runs; the
    kernel drops it when the process ends, however it ends. Taken again by the process that holds
    it, it nests. Held by another process: ``InUse`` (one line naming ``what`` and that process's
    pid, then ``hint``), or with ``wait`` block until it is free (``on_wait(pid)`` first)."""
    import fcntl

    key = os.path.realpath(path)
    held = _HELD.get(key)
    if held and held[0] == os.getpid():
        _HELD[key] = (held[0], held[1] + 1, held[2])
        try:
            yield
        finally:
            pid, depth, fd = _HELD[key]
            _HELD[key] = (pid, depth - 1, fd)
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _holder(fd)
            by = f"process {pid}" if pid else "another process"
            if not wait:
                raise InUse(f"{what} is in use by {by}{hint}") from None
            if on_wait is not None:
                on_wait(pid)
            fcntl.flock(fd, fcntl.LOCK_EX)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _HELD[key] = (os.getpid(), 1, fd)
        try:
            yield
        finally:
            _HELD.pop(key, None)
    finally:
        os.close(fd)  # releases the lock


def lock_is_free(path: str) -> bool:
    """Whether no process holds ``path``'s lock (:func:`file_lock`) now: taken and let go at once."""
    import fcntl

    key = os.path.realpath(path)
    held = _HELD.get(key)
    if held and held[0] == os.getpid():
        return False
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def _holder(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text.isdigit() else None
    except (OSError, ValueError):
        return None


class CsvLog:
    """Append-only CSV with a fixed header; every row is appended and flushed on its own. A file
    that exists keeps its own header (a run continued from one written by an earlier version):
    the row's other keys are left out, so that every line has the header's fields."""

    def __init__(self, path: str, columns: tuple[str, ...]):
        self.path = path
        self.columns = columns
        if not os.path.exists(path):
            with open(path, "w", newline="") as f:
                csv.DictWriter(f, fieldnames=columns).writeheader()
        else:
            with open(path, newline="") as f:
                header = next(csv.reader(f), None)
            if header:
                self.columns = tuple(header)

    def write(self, **row) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore").writerow(row)


def read_csv(path: str) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
