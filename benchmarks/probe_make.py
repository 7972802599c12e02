"""Probe every argument of ``pz_faultyrobots.make`` (both envs) and of ``Fault`` with odd values.

For each keyword of ``faulty_ant-v0`` and ``soccer_twos-v0`` (read from the constructors'
signatures) and each field of ``Fault`` (and a set of fault strings), a fixed table of odd values
(``None``, ``True``, ``-1``, ``0.5``, ``-0.0``, ``1e308``, ``inf``, ``nan``, ``2**63``, ``10**6``,
``10**5000``, strings, lists, dicts, ...) is tried: ``make(id, arg=value)``, ``reset(seed=0)`` and
one step with sampled actions (and a 32 × 24 frame for the camera arguments); for a ``Fault``,
construction, ``str()`` and parsing the string back. Each case is classified as

* ``kept``: accepted, and the value the env (or fault) keeps is the one given (``True`` is not
  taken for ``1`` nor ``1`` for ``True``; a list equals a tuple of the same items);
* ``clean``: ``ValueError``/``TypeError`` raised while the env (fault) is built, by the package's
  own code, with a message naming the argument;
* ``crash``: any other exception (``MemoryError``, ``OverflowError``, an error raised only at
  ``reset``/``step``/``render``, one whose message does not name the argument, one raised inside
  NumPy/MuJoCo/Gymnasium, ``str(fault)`` failing), a dead process, or a value accepted that makes
  the first step non-finite or flagged ``physics_unstable``;
* ``hang``: the case ran past the time limit (``--timeout``, 20 s);
* ``changed``: accepted, but the value kept differs from the one given (e.g. ``max_cycles=-1``
  running with 1000, ``width=480.7`` with 480, ``fault_observation="no"`` with ``True``).

The cases run one at a time in a worker process that is reused (started again only after a hang
or a death), with its address space limited (``--memory-gib``, 3) so that an allocation past the
machine fails at once as a ``MemoryError`` instead of swapping. The counts are printed and every
case is written to ``--out`` (JSON)::

    python benchmarks/probe_make.py --out /tmp/probe_after.json
    cd /tmp/base && PYTHONPATH=/tmp/base python /path/to/benchmarks/probe_make.py --out /tmp/probe_before.json

Only the public API is used (``make``, ``Fault``, ``Fault.parse``, attributes the envs keep), so
the same script probes an older checkout.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import numbers
import os
import select
import subprocess
import sys
import time
import traceback

os.environ.setdefault("MUJOCO_GL", "egl")

INF, NAN = math.inf, math.nan
CLASSES = ("kept", "clean", "crash", "hang", "changed")


def _np():
    import numpy as np

    return np


# -- the value tables -------------------------------------------------------------------------
# Each entry: (label, factory). Factories build the value inside the worker, so huge or odd
# objects never cross the pipe and every run builds the same ones.
def _ints():
    np = _np()
    return [("None", None), ("True", True), ("-1", -1), ("0", 0), ("0.5", 0.5), ("2.0", 2.0), ("inf", INF),
            ("nan", NAN), ("2**63", 2**63), ("10**6", 10**6), ("10**5000", 10**5000), ("'3'", "3"),
            ("np.int64(2)", np.int64(2))]


def _floats():
    np = _np()
    return [("None", None), ("True", True), ("-1", -1), ("-0.0", -0.0), ("0.5", 0.5), ("1e308", 1e308),
            ("inf", INF), ("-inf", -INF), ("nan", NAN), ("10**5000", 10**5000), ("'1.0'", "1.0"),
            ("np.float32(0.5)", np.float32(0.5))]


def _bools():
    np = _np()
    return [("None", None), ("0", 0), ("1", 1), ("'False'", "False"), ("0.5", 0.5), ("[]", []),
            ("np.bool_(False)", np.bool_(False))]


def _choices(valid: str):
    return [("None", None), ("3", 3), ("True", True), ("''", ""), ("'bogus'", "bogus"), ("[]", []),
            (f"{valid.upper()!r}", valid.upper())]


def _names(valid: str):
    return [("None", None), ("3", 3), ("''", ""), ("'bogus'", "bogus"), ("[3]", [3]), ("{}", {}),
            ("['bogus']", ["bogus"]), (repr(valid), valid), (f"[{valid!r}, {valid!r}]", [valid, valid])]


def _pairs():
    np = _np()
    return [("None", None), ("3", 3), ("'ab'", "ab"), ("(1,)", (1,)), ("(nan, 1)", (NAN, 1)), ("(1, 0)", (1, 0)),
            ("('a', 'b')", ("a", "b")), ("(-inf, inf)", (-INF, INF)), ("(0, 10**5000)", (0, 10**5000)),
            ("(True, 1)", (True, 1)), ("[0.1, 0.9]", [0.1, 0.9]), ("np.array([0.1, 0.9])", np.array([0.1, 0.9]))]


def _faults(target: str):
    huge = "9" * 5000
    return [("3", 3), ("{}", {}), ("b'x'", b"x"), ("[3]", [3]), ("'dead(nobody)'", "dead(nobody)"),
            ("'melt(T)'", f"melt({target})"), (f"'dead(T, end_episode=<5000 digits>)'", f"dead({target}, end_episode={huge})"),
            ("'weak(T, magnitude=nan)'", f"weak({target}, magnitude=nan)"),
            ("'delay(T, magnitude=1000000)'", f"delay({target}, magnitude=1000000)"),
            ("'dead(T, start_step=2**63)'", f"dead({target}, start_step={2**63})"),
            ("'noisy(T, magnitude=1e308)'", f"noisy({target}, magnitude=1e308)"),
            ("['dead(T, start_episode=2**63-1)']", [f"dead({target}, start_episode={2**63 - 1})"])]


def _dtypes():
    np = _np()
    return [("None", None), ("3", 3), ("'float16'", "float16"), ("'int32'", "int32"), ("[]", []),
            ("np.float32", np.float32), ("'FLOAT32'", "FLOAT32")]


def _ant_table() -> dict:
    np = _np()
    groups = [["hip_1", "ankle_1"], ["hip_2", "ankle_2"], ["hip_3", "ankle_3"], ["hip_4", "ankle_4"]]
    return {
        "partition": [("None", None), ("3", 3), ("'3x3'", "3x3"), ("''", ""), ("[]", []), ("[[]]", [[]]),
                      ("['hip_1', ...] (flat)", [g for pair in groups for g in pair]), ("[[1]]", [[1]]),
                      ("[['hip_1']] * 2", [["hip_1"], ["hip_1"]]), ("'4X2'", "4X2"), ("groups as tuples", tuple(map(tuple, groups)))],
        "obsk": _ints(),
        "local_categories": [("3", 3), ("'qpos'", "qpos"), ("[]", []), ("[['qpos']]", [["qpos"]]),
                             ("[[1], [1]]", [[1], [1]]), ("[['torque'], ['qpos']]", [["torque"], ["qpos"]]),
                             ("[{}, {}]", [{}, {}]), ("[['qpos']] * 10**6", [["qpos"]] * 10**6),
                             ("(('qpos',), ('qpos',))", (("qpos",), ("qpos",)))],
        "global_categories": _names("qpos"),
        "faults": _faults("leg_1"),
        "fault_observation": _bools(),
        "pad_observations": _bools(),
        "observation_dtype": _dtypes(),
        "max_cycles": _ints(),
        "render_mode": _choices("rgb_array"),
        "xml_file": [("None", None), ("3.0", 3.0), ("''", ""), ("'no_such.xml'", "no_such.xml"), ("'/dev/zero'", "/dev/zero"),
                     ("'/etc/hostname'", "/etc/hostname"), ("'/'", "/"), ("'humanoid.xml'", "humanoid.xml"),
                     ("'ant.xml\\x00'", "ant.xml\x00"), ("b'ant.xml'", b"ant.xml"), ("['ant.xml']", ["ant.xml"])],
        "frame_skip": _ints(),
        "forward_reward_weight": _floats(),
        "ctrl_cost_weight": _floats(),
        "contact_cost_weight": _floats(),
        "healthy_reward": _floats(),
        "main_body": _ints() + [("'head'", "head"), ("'torso'", "torso"), ("''", "")],
        "terminate_when_unhealthy": _bools(),
        "healthy_z_range": _pairs(),
        "contact_force_range": _pairs(),
        "reset_noise_scale": _floats(),
        "exclude_current_positions_from_observation": _bools(),
        "include_cfrc_ext_in_observation": _bools(),
        "width": _ints() + [("480.7", 480.7)],
        "height": _ints() + [("480.7", 480.7)],
        "camera_id": _ints() + [("-2", -2)],
        "camera_name": [("3", 3), ("''", ""), ("'bogus'", "bogus"), ("['track']", ["track"]), ("b'track'", b"track"),
                        ("True", True)],
        "default_camera_config": [("3", 3), ("[]", []), ("{'zoom': 2}", {"zoom": 2}), ("{'distance': nan}", {"distance": NAN}),
                                  ("{'distance': -1}", {"distance": -1}), ("{'distance': 'far'}", {"distance": "far"}),
                                  ("{'lookat': [1, 2]}", {"lookat": [1, 2]}), ("{'lookat': 'abc'}", {"lookat": "abc"}),
                                  ("{'trackbodyid': 99}", {"trackbodyid": 99}), ("{'trackbodyid': 1.5}", {"trackbodyid": 1.5}),
                                  ("{'elevation': inf}", {"elevation": INF}),
                                  ("{'lookat': np.zeros(3)}", {"lookat": np.zeros(3)})],
    }


def _soccer_table() -> dict:
    return {
        "action_type": _choices("discrete"),
        "obs_type": _choices("rays"),
        "frame_stack": _ints(),
        "reward_mode": _choices("roles"),
        "shaping": _names("ball_seen"),
        "shaping_roles": _names("goalie"),
        "shaping_weights": [("3", 3), ("[]", []), ("{'ball_seen': 1}", {"ball_seen": 1}), ("{'ball_to_goal': nan}", {"ball_to_goal": NAN}),
                            ("{'ball_to_goal': 1e308}", {"ball_to_goal": 1e308}), ("{'ball_to_goal': 'x'}", {"ball_to_goal": "x"}),
                            ("{'ball_to_goal': True}", {"ball_to_goal": True}), ("{'guard_goal': {'keeper': 1}}", {"guard_goal": {"keeper": 1}}),
                            ("{'guard_goal': {'goalie': 10**5000}}", {"guard_goal": {"goalie": 10**5000}}),
                            ("{'ball_to_goal': 0.05}", {"ball_to_goal": 0.05})],
        "terminate_on_goal": _bools(),
        "max_cycles": _ints(),
        "kickoff_jitter": _floats(),
        "kick_speed": _floats(),
        "ray_length": _floats(),
        "faults": _faults("blue_striker"),
        "fault_observation": _bools(),
        "observation_dtype": _dtypes(),
        "vector_scale": _bools(),
        "render_mode": _choices("rgb_array"),
        "width": _ints() + [("480.7", 480.7)],
        "height": _ints() + [("480.7", 480.7)],
        "camera": _choices("top"),
    }


def _fault_table() -> list:
    """(field or 'parse', label, factory of the Fault kwargs or the string)."""
    np = _np()
    cases = []
    for label, value in [("None", None), ("3", 3), ("''", ""), ("'leg 1'", "leg 1"), ("['leg_1', 3]", ["leg_1", 3]),
                         ("('leg_1', 'leg_1')", ("leg_1", "leg_1")), ("[]", []), ("b'leg_1'", b"leg_1"),
                         ("['leg_1']", ["leg_1"]), ("'1leg'", "1leg")]:
        cases.append(("target", label, {"target": value}))
    for label, value in [("None", None), ("3", 3), ("''", ""), ("'DEAD'", "DEAD"), ("[]", []), ("True", True)]:
        cases.append(("kind", label, {"target": "leg_1", "kind": value}))
    for label, value in _floats():
        cases.append(("magnitude", f"weak {label}", {"target": "leg_1", "kind": "weak", "magnitude": value}))
    for label, value in [("2.5", 2.5), ("0", 0), ("1001", 1001), ("10**5000", 10**5000), ("5.0", 5.0), ("True", True),
                         ("np.int64(5)", np.int64(5)), ("1000", 1000)]:
        cases.append(("magnitude", f"delay {label}", {"target": "leg_1", "kind": "delay", "magnitude": value}))
    for label, value in [("0", 0), ("-0.0", -0.0), ("1e-300", 1e-300), ("100.1", 100.1), ("inf", INF), ("'0.1'", "0.1")]:
        cases.append(("magnitude", f"noisy {label}", {"target": "leg_1", "kind": "noisy", "magnitude": value}))
    cases.append(("magnitude", "dead 0.5", {"target": "leg_1", "kind": "dead", "magnitude": 0.5}))
    for field in ("start_episode", "end_episode", "start_step", "end_step"):
        for label, value in _ints() + [("2**63-1", 2**63 - 1)]:
            if field.startswith("end") and value is None:
                continue  # None is the default there
            kwargs = {"target": "leg_1", field: value}
            cases.append((field, label, kwargs))
    for label, value in _floats():
        cases.append(("probability", label, {"target": "leg_1", "probability": value}))
    huge = "9" * 5000
    texts = [f"dead(leg_1, end_episode={huge})", "dead(leg_1, start_step=1.5)", "dead(leg_1, start_step=soon)",
             "weak(leg_1, magnitude=1e999)", "delay(leg_1, magnitude=nan)", "dead(leg_1, probability=inf)",
             "dead(leg_1, start_step=-0)", f"dead(leg_1, start_step={2**63})", f"dead(leg_1, start_step={2**63 - 1})",
             "dead(leg_1, probability=-1e-320)", "delay(leg_1, magnitude=1e3)", "weak(leg_1, magnitude=0x1)",
             "dead(leg_1, start_episode=1_000)", "noisy(leg_1, magnitude=5e-324)"]
    for text in texts:
        label = text if len(text) < 60 else text[:40] + f"...<{len(text)} chars>"
        cases.append(("parse", label, text))
    cases.append(("parse", "3 (not a str)", 3))
    return cases


def build_cases() -> list[dict]:
    """Every case, in a fixed order: {'id', 'group', 'arg', 'label'} (+ how to build it)."""
    import inspect

    from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv
    from pz_faultyrobots.soccer.soccer_twos import SoccerTwosEnv

    cases = []
    for env_id, cls, table in (("faulty_ant-v0", FaultyAntEnv, _ant_table()), ("soccer_twos-v0", SoccerTwosEnv, _soccer_table())):
        signature = [name for name in inspect.signature(cls.__init__).parameters if name != "self"]
        missing = [name for name in signature if name not in table]
        if missing:
            raise SystemExit(f"probe_make: no value table for {env_id} arguments {missing}")
        for arg in signature:
            for label, value in table[arg]:
                cases.append({"group": env_id, "arg": arg, "label": label, "value": value})
    for field, label, spec in _fault_table():
        cases.append({"group": "Fault.parse" if field == "parse" else "Fault", "arg": field, "label": label, "value": spec})
    for i, case in enumerate(cases):
        case["id"] = i
    return cases


# -- the worker -------------------------------------------------------------------------------
_RENDERED = {"camera_id", "camera_name", "default_camera_config", "camera"}
_LIBRARIES = (os.sep + "numpy" + os.sep, os.sep + "mujoco" + os.sep, os.sep + "gymnasium" + os.sep,
              os.sep + "pettingzoo" + os.sep)


def _same(given, kept) -> bool:
    np = _np()
    bools = (bool, np.bool_)
    if isinstance(given, bools) or isinstance(kept, bools):
        return isinstance(given, bools) and isinstance(kept, bools) and bool(given) == bool(kept)
    if isinstance(given, numbers.Number) and isinstance(kept, numbers.Number):
        if isinstance(given, numbers.Real) and isinstance(kept, numbers.Real):
            try:
                if math.isnan(given) and math.isnan(kept):
                    return True
            except OverflowError:
                pass
        return given == kept
    if isinstance(given, (list, tuple, np.ndarray)) and isinstance(kept, (list, tuple, np.ndarray)):
        return len(given) == len(kept) and all(_same(g, k) for g, k in zip(given, kept))
    if isinstance(given, dict) and isinstance(kept, dict):
        return given.keys() == kept.keys() and all(_same(given[k], kept[k]) for k in given)
    try:
        return bool(given == kept)
    except Exception:
        return False


_UNCHECKED = object()


def _kept_value(env, arg: str, given):
    """(expected, kept) for an accepted env argument; expected ``_UNCHECKED``: not checkable."""
    np = _np()
    import mujoco

    physics = env.physics
    model = physics.model
    if arg == "partition":
        from pz_faultyrobots.ant.layout import PARTITIONS

        expected = PARTITIONS.get(given) if isinstance(given, str) else [list(g) for g in given]
        return expected, env.partition
    if arg in ("global_categories", "shaping"):
        return ((given,) if isinstance(given, str) else tuple(given)), getattr(env, arg)
    if arg == "shaping_roles":
        roles = (given,) if isinstance(given, str) else tuple(given)
        shaped = sorted({p.split("_")[1] for p, s in zip(env.possible_agents, env._shaped) if s})
        return sorted(set(roles)), shaped
    if arg == "shaping_weights":
        return given, {k: env.shaping_weights[k] for k in given} if isinstance(given, dict) else None
    if arg == "faults":
        from pz_faultyrobots.faults import parse_faults

        return parse_faults(given), env.faults
    if arg == "observation_dtype":
        return np.dtype(given), env.observation_dtype
    if arg == "xml_file":
        return _UNCHECKED, None
    if arg in ("width", "height"):
        return given, getattr(env, "_" + arg)
    if arg == "camera_id":
        return (None if given == -1 else given), env._camera_id
    if arg == "camera_name":
        return given, model.camera(env._camera_id).name
    if arg == "camera":
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, given), env._camera_id
    if arg == "default_camera_config":
        return given, {k: env._camera_config[k] for k in given}
    if arg == "main_body":
        if isinstance(given, str):
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, given), physics.main_body
        return given, physics.main_body
    physics_names = {"healthy_reward": "healthy_reward_weight",
                     "exclude_current_positions_from_observation": "exclude_current_positions",
                     "include_cfrc_ext_in_observation": "include_cfrc_ext"}
    for owner, name in ((env, arg), (physics, physics_names.get(arg, arg))):
        if hasattr(owner, name):
            return given, getattr(owner, name)
    return _UNCHECKED, None


def _classify_error(error: BaseException, arg: str, phase: str) -> tuple[str, str]:
    frames = traceback.extract_tb(error.__traceback__)
    where = frames[-1].filename if frames else ""
    detail = f"{phase}: {type(error).__name__}: {_text(error)}"
    if not isinstance(error, (ValueError, TypeError)) or phase != "make":
        return "crash", detail
    if any(lib in where for lib in _LIBRARIES):
        return "crash", detail + f" (raised in {where})"
    name = "fault" if arg in ("faults", "parse") else arg
    if name.lower() not in _text(error).lower():
        return "crash", detail + " (the message does not name the argument)"
    return "clean", detail


def _text(error) -> str:
    try:
        text = str(error)
    except Exception as inner:  # noqa: BLE001
        text = f"<str() failed: {type(inner).__name__}>"
    return text if len(text) < 400 else text[:400] + "..."


def run_case(case: dict) -> tuple[str, str]:
    np = _np()
    import pz_faultyrobots
    from pz_faultyrobots import Fault

    group, arg, value = case["group"], case["arg"], case["value"]
    if group.startswith("Fault"):
        phase = "make"
        try:
            fault = Fault.parse(value) if group == "Fault.parse" else Fault(**value)
            phase = "str"
            text = str(fault)
            phase = "parse back"
            back = Fault.parse(text)
        except BaseException as error:  # noqa: BLE001
            return _classify_error(error, arg, phase)
        if back != fault:
            return "changed", f"str() {text!r} parses to another fault"
        if group == "Fault":
            for field, given in value.items():
                kept = fault.candidates if field == "target" else getattr(fault, field)
                if field == "target":
                    given = (given,) if isinstance(given, str) else tuple(given)
                if field == "magnitude" and given is None:
                    continue  # None takes the kind's default
                if not _same(given, kept):
                    return "changed", f"{field}: given {given!r}, kept {kept!r}"
        return "kept", text if len(text) < 200 else text[:200] + "..."

    kwargs = {arg: value}
    if arg in _RENDERED:
        kwargs.update(render_mode="rgb_array", width=32, height=24)
    phase = "make"
    env = None
    try:
        env = pz_faultyrobots.make(group, **kwargs)
        phase = "reset"
        env.reset(seed=0)
        phase = "step"
        for agent in env.possible_agents:
            env.action_space(agent).seed(0)
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, _, _, infos = env.step(actions)
        if env.render_mode == "rgb_array":
            phase = "render"
            frame = env.render()
            if frame is None or frame.shape != (env._height, env._width, 3):
                return "crash", f"render gave {None if frame is None else frame.shape}"
        phase = "check"
        finite = all(np.isfinite(o).all() for o in observations.values()) and all(
            math.isfinite(r) for r in rewards.values())
        unstable = any(info.get("physics_unstable", 0) for info in infos.values())
        if not finite or unstable:
            return "crash", f"accepted, but the first step is {'non-finite' if not finite else 'physics_unstable'}"
        expected, kept = _kept_value(env, arg, value)
        if expected is not _UNCHECKED and not _same(expected, kept):
            return "changed", f"given {_short(expected)}, kept {_short(kept)}"
        return "kept", "" if expected is not _UNCHECKED else "accepted (kept value not checkable)"
    except BaseException as error:  # noqa: BLE001
        return _classify_error(error, arg, phase)
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:  # noqa: BLE001
                pass


def _short(value) -> str:
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001
        text = f"<{type(value).__name__}>"
    return text if len(text) < 120 else text[:120] + "..."


def worker(memory_gib: float) -> None:
    import resource

    limit = int(memory_gib * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything a library prints goes to stderr, not into the results
    sys.stdout = sys.stderr
    import warnings

    warnings.simplefilter("ignore")
    cases = build_cases()
    import pz_faultyrobots

    out.write(json.dumps({"ready": len(cases), "package": pz_faultyrobots.__file__}) + "\n")
    for line in sys.stdin:
        i = int(line)
        start = time.perf_counter()
        verdict, detail = run_case(cases[i])
        out.write(json.dumps({"id": i, "class": verdict, "detail": detail,
                              "seconds": round(time.perf_counter() - start, 4)}) + "\n")


# -- the parent -------------------------------------------------------------------------------
class Worker:
    def __init__(self, memory_gib: float, log):
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--worker", "--memory-gib", str(memory_gib)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True, bufsize=1,
        )
        self.buffer = ""
        ready = self.read(120)
        if ready is None or "ready" not in ready:
            raise SystemExit(f"probe_make: the worker did not start ({ready})")
        self.n_cases, self.package = ready["ready"], ready["package"]

    def read(self, timeout: float):
        deadline = time.monotonic() + timeout
        fd = self.process.stdout.fileno()
        while "\n" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 65536).decode()
                if not chunk:
                    return {"dead": self.process.wait()}
                self.buffer += chunk
        line, self.buffer = self.buffer.split("\n", 1)
        return json.loads(line)

    def run(self, i: int, timeout: float):
        try:
            self.process.stdin.write(f"{i}\n")
            self.process.stdin.flush()
        except BrokenPipeError:
            return {"dead": self.process.wait()}
        return self.read(timeout)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()  # the worker this probe started, by its own handle
        self.process.wait()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", help="JSON file for every case and the counts (required)")
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds a case may take before it is a hang")
    parser.add_argument("--memory-gib", type=float, default=3.0, help="address-space limit of the worker, GiB")
    parser.add_argument("--only", default=None, help="probe only the cases whose group or arg contains this")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.memory_gib)
        return 0
    if not args.out:
        parser.error("--out is required")

    # the labels (the worker builds the values itself)
    cases = [{k: v for k, v in c.items() if k != "value"} for c in build_cases()]
    selected = [c for c in cases if args.only is None or args.only in c["group"] or args.only == c["arg"]]
    log = open(args.out + ".worker.log", "w")
    started = time.perf_counter()
    work = Worker(args.memory_gib, log)
    print(f"probe_make: {len(selected)} cases against {work.package}", flush=True)
    results = []
    for case in selected:
        reply = work.run(case["id"], args.timeout)
        if reply is None or "dead" in reply:
            verdict = "hang" if reply is None else "crash"
            detail = (f"ran past {args.timeout:g} s" if reply is None
                      else f"the process died (exit status {reply['dead']})")
            work.kill()
            work = Worker(args.memory_gib, log)
            reply = {"class": verdict, "detail": detail, "seconds": args.timeout if reply is None else None}
        results.append({**case, **{k: reply[k] for k in ("class", "detail", "seconds")}})
    work.kill()
    log.close()

    counts = collections.Counter(r["class"] for r in results)
    by_group = {}
    for r in results:
        by_group.setdefault(r["group"], collections.Counter())[r["class"]] += 1
    summary = {
        "package": work.package,
        "cases": len(results),
        "counts": {c: counts.get(c, 0) for c in CLASSES},
        "by_group": {g: {c: n.get(c, 0) for c in CLASSES} for g, n in by_group.items()},
        "seconds": round(time.perf_counter() - started, 1),
    }
    with open(args.out, "w") as file:
        json.dump({"summary": summary, "results": results}, file, indent=1)
    print(f"{'group':<16}" + "".join(f"{c:>9}" for c in CLASSES))
    for group, n in summary["by_group"].items():
        print(f"{group:<16}" + "".join(f"{n[c]:>9}" for c in CLASSES))
    print(f"{'total':<16}" + "".join(f"{summary['counts'][c]:>9}" for c in CLASSES)
          + f"   ({len(results)} cases, {summary['seconds']} s)")
    bad = [r for r in results if r["class"] in ("crash", "hang", "changed")]
    for r in bad:
        print(f"  {r['class']:<8} {r['group']} {r['arg']}={r['label']}: {r['detail'][:160]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
