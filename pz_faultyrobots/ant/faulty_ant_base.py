"""Ant physics and reward, numerically identical to Gymnasium's ``Ant-v5``. No PettingZoo here.

The asset is Gymnasium's own ``ant.xml`` (loaded from the installed package, so the physics is
the one Gymnasium ships); the reward terms, health check, reset noise and observation follow
``gymnasium/envs/mujoco/ant_v5.py`` term by term, written as a small hot loop over one
``MjModel``/``MjData`` pair that is never recompiled.

Every argument is checked (:func:`check_ant_kwargs`) before the model is compiled; the bounds
(Ant-v5 itself has none) are:

=============================================  ================================================
argument                                       accepted
=============================================  ================================================
``xml_file``                                   a str or path of a regular file of at most
                                               :data:`MAX_XML_BYTES` (64 MiB); a bare name is one
                                               of Gymnasium's MuJoCo assets
``frame_skip``                                 an int in [1, :data:`MAX_FRAME_SKIP`] (1000)
``forward_reward_weight``, ``ctrl_cost_weight``,  a finite number in [-1e6, 1e6]
``contact_cost_weight``, ``healthy_reward``    (:data:`~pz_faultyrobots.arguments.MAX_WEIGHT`)
``main_body``                                  a body name, or an int in [0, nbody)
``terminate_when_unhealthy``,                  ``True`` or ``False``
``exclude_current_positions_from_observation``,
``include_cfrc_ext_in_observation``
``healthy_z_range``, ``contact_force_range``   ``(low, high)``: two numbers, ±inf allowed, no
                                               NaN, ``low <= high``
``reset_noise_scale``                          a number in [0, :data:`MAX_RESET_NOISE`] (10)
``width``, ``height``                          ints in [1, 8192]
=============================================  ================================================
"""

from __future__ import annotations

import math
import os

import gymnasium.envs.mujoco
import mujoco
import numpy as np

from pz_faultyrobots.arguments import (
    MAX_WEIGHT,
    check_bool,
    check_int,
    check_range_pair,
    check_real,
    is_int,
    shown,
)
from pz_faultyrobots.env_common import check_frame_size
from pz_faultyrobots.stability import BlowUpDetector

GYMNASIUM_ASSETS = os.path.join(os.path.dirname(gymnasium.envs.mujoco.__file__), "assets")
#: Most physics steps per env step: 1000 steps of Ant-v5's 0.01 s are 10 s of simulated time per
#: action (and about 0.1 s of computing), far past any useful control rate.
MAX_FRAME_SKIP = 1000
#: Largest ``reset_noise_scale``: uniform noise of ±10 on the joint angles (radians) and the
#: torso's position, Gaussian noise of std 10 on the velocities, already far past a useful spread
#: (Ant-v5's default is 0.1).
MAX_RESET_NOISE = 10.0
#: Largest MJCF file read for ``xml_file`` (Gymnasium's ant.xml is 5 KiB).
MAX_XML_BYTES = 64 * 2**20


def resolve_xml(xml_file) -> str:
    """Gymnasium's rule: a bare file name is looked up among Gymnasium's MuJoCo assets.

    ``xml_file`` is a ``str`` or ``os.PathLike`` naming a regular file of at most
    :data:`MAX_XML_BYTES` (no directory, device or FIFO: MuJoCo would read those forever)."""
    if isinstance(xml_file, os.PathLike):
        xml_file = os.fspath(xml_file)
    if not isinstance(xml_file, str):
        raise TypeError(f"xml_file must be a str (a file name or path of an MJCF model), got {shown(xml_file)} "
                        f"({type(xml_file).__name__})")
    if not xml_file or "\0" in xml_file:
        raise ValueError(f"xml_file must name an MJCF file (e.g. 'ant.xml'), got {shown(xml_file)}")
    if xml_file.startswith(("/", "~", ".")) or os.sep in xml_file:
        path = os.path.expanduser(xml_file)
    else:
        path = os.path.join(GYMNASIUM_ASSETS, xml_file)
    if not os.path.exists(path):
        raise ValueError(f"xml_file {shown(xml_file)} not found (looked for {shown(path, 200)})")
    if not os.path.isfile(path):
        raise ValueError(f"xml_file {shown(xml_file)} is not a regular file ({shown(path, 200)})")
    size = os.path.getsize(path)
    if size > MAX_XML_BYTES:
        raise ValueError(f"xml_file {shown(xml_file)} has {size} bytes; an MJCF file of at most "
                         f"{MAX_XML_BYTES} bytes (64 MiB) is read")
    return path


def check_ant_kwargs(
    xml_file="ant.xml",
    frame_skip=5,
    forward_reward_weight=1.0,
    ctrl_cost_weight=0.5,
    contact_cost_weight=5e-4,
    healthy_reward=1.0,
    main_body=1,
    terminate_when_unhealthy=True,
    healthy_z_range=(0.2, 1.0),
    contact_force_range=(-1.0, 1.0),
    reset_noise_scale=0.1,
    exclude_current_positions_from_observation=True,
    include_cfrc_ext_in_observation=True,
    width=480,
    height=480,
) -> dict:
    """The Ant-v5 keyword arguments checked against the bounds of the module docstring, as the
    values the physics keeps (``xml_file`` resolved to a path; ``main_body``'s range is checked
    against the model once it is compiled)."""
    checked = {"xml_path": resolve_xml(xml_file), "frame_skip": check_int("frame_skip", frame_skip, 1, MAX_FRAME_SKIP)}
    for name, value in (
        ("forward_reward_weight", forward_reward_weight),
        ("ctrl_cost_weight", ctrl_cost_weight),
        ("contact_cost_weight", contact_cost_weight),
        ("healthy_reward", healthy_reward),
    ):
        checked[name] = check_real(name, value, -MAX_WEIGHT, MAX_WEIGHT)
    if not (isinstance(main_body, str) or is_int(main_body)):
        raise TypeError(f"main_body must be a body name (str) or an int body index in [0, nbody), got "
                        f"{shown(main_body)} ({type(main_body).__name__})")
    checked["main_body"] = main_body if isinstance(main_body, str) else int(main_body)
    for name, value in (
        ("terminate_when_unhealthy", terminate_when_unhealthy),
        ("exclude_current_positions_from_observation", exclude_current_positions_from_observation),
        ("include_cfrc_ext_in_observation", include_cfrc_ext_in_observation),
    ):
        checked[name] = check_bool(name, value)
    checked["healthy_z_range"] = check_range_pair("healthy_z_range", healthy_z_range)
    checked["contact_force_range"] = check_range_pair("contact_force_range", contact_force_range)
    # + 0.0: -0.0 is 0 (NumPy's uniform(-0.0, 0.0) refuses its bounds otherwise)
    checked["reset_noise_scale"] = check_real("reset_noise_scale", reset_noise_scale, 0.0, MAX_RESET_NOISE) + 0.0
    checked["width"], checked["height"] = check_frame_size(width, height)
    return checked


class AntPhysics:
    """One Ant simulation: reset, step with an applied control, observation and reward terms."""

    def __init__(
        self,
        xml_file: str = "ant.xml",
        frame_skip: int = 5,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.5,
        contact_cost_weight: float = 5e-4,
        healthy_reward: float = 1.0,
        main_body: int | str = 1,
        terminate_when_unhealthy: bool = True,
        healthy_z_range: tuple[float, float] = (0.2, 1.0),
        contact_force_range: tuple[float, float] = (-1.0, 1.0),
        reset_noise_scale: float = 0.1,
        exclude_current_positions_from_observation: bool = True,
        include_cfrc_ext_in_observation: bool = True,
        width: int = 480,
        height: int = 480,
    ):
        c = check_ant_kwargs(  # every argument, before the model is compiled
            xml_file, frame_skip, forward_reward_weight, ctrl_cost_weight, contact_cost_weight, healthy_reward,
            main_body, terminate_when_unhealthy, healthy_z_range, contact_force_range, reset_noise_scale,
            exclude_current_positions_from_observation, include_cfrc_ext_in_observation, width, height,
        )
        try:
            self.model = mujoco.MjModel.from_xml_path(c["xml_path"])
        except ValueError as error:  # MuJoCo's parse or compile error, e.g. a file that is no MJCF
            raise ValueError(f"xml_file {shown(xml_file)} is not a MuJoCo model MuJoCo can load: "
                             f"{shown(str(error).strip(), 300)}") from None
        # Let the offscreen buffer hold the requested frame size (as Gymnasium's MujocoEnv).
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, c["width"])
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, c["height"])
        self.data = mujoco.MjData(self.model)
        self.init_qpos = self.data.qpos.ravel().copy()
        self.init_qvel = self.data.qvel.ravel().copy()
        self.frame_skip = c["frame_skip"]
        self.dt = self.model.opt.timestep * self.frame_skip

        self.forward_reward_weight = c["forward_reward_weight"]
        self.ctrl_cost_weight = c["ctrl_cost_weight"]
        self.contact_cost_weight = c["contact_cost_weight"]
        self.healthy_reward_weight = c["healthy_reward"]
        self.terminate_when_unhealthy = c["terminate_when_unhealthy"]
        self.healthy_z_range = c["healthy_z_range"]
        self.contact_force_range = c["contact_force_range"]
        self.reset_noise_scale = c["reset_noise_scale"]
        self.exclude_current_positions = c["exclude_current_positions_from_observation"]
        self.include_cfrc_ext = c["include_cfrc_ext_in_observation"]
        main_body = c["main_body"]
        if isinstance(main_body, str):
            body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, main_body)
            if body < 0:
                names = [self.model.body(i).name for i in range(self.model.nbody)]
                raise ValueError(f"Unknown main_body {shown(main_body)}; bodies: {names}")
            main_body = body
        if not 0 <= main_body < self.model.nbody:
            raise ValueError(f"main_body index must be in [0, {self.model.nbody}), got {shown(main_body)}")
        self.main_body = int(main_body)
        self._qpos_start = 2 if self.exclude_current_positions else 0
        self.ctrl_low = self.model.actuator_ctrlrange[:, 0].copy()
        self.ctrl_high = self.model.actuator_ctrlrange[:, 1].copy()
        # MuJoCo's divergence warnings, non-finite or implausible velocities (stability.py).
        self.blew_up = BlowUpDetector(self.model, self.data)
        self._clipped = np.zeros_like(self.data.cfrc_ext)  # scratch for the clipped forces

    # -- state -------------------------------------------------------------------------------
    def reset(self, np_random: np.random.Generator) -> None:
        """Ant-v5's reset: uniform qpos noise, Gaussian qvel noise, from ``np_random``."""
        mujoco.mj_resetData(self.model, self.data)
        scale = self.reset_noise_scale
        qpos = self.init_qpos + np_random.uniform(low=-scale, high=scale, size=self.model.nq)
        qvel = self.init_qvel + scale * np_random.standard_normal(self.model.nv)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)
        self.blew_up.reset()

    def contact_forces(self) -> np.ndarray:
        """``cfrc_ext`` of every body, clipped to ``contact_force_range`` (Ant-v5)."""
        low, high = self.contact_force_range
        return np.clip(self.data.cfrc_ext, low, high)

    def observation(self, contact_forces: np.ndarray | None = None) -> np.ndarray:
        """Ant-v5's observation: qpos (without x, y by default), qvel, clipped cfrc_ext[1:]."""
        data = self.data
        position = data.qpos[self._qpos_start:]
        if self.include_cfrc_ext:
            if contact_forces is None:
                contact_forces = self.contact_forces()
            return np.concatenate((position, data.qvel, contact_forces[1:].ravel()))
        return np.concatenate((position, data.qvel))

    def is_healthy(self) -> bool:
        """Finite state and torso height inside ``healthy_z_range`` (Ant-v5)."""
        data = self.data
        low, high = self.healthy_z_range
        finite = np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
        return bool(finite and low <= data.qpos[2] <= high)

    # -- dynamics ----------------------------------------------------------------------------
    def step(self, applied: np.ndarray):
        """Apply ``applied`` (already clipped, faults applied) for ``frame_skip`` substeps.

        Returns ``(observation, reward, terms, unhealthy, unstable)`` where ``terms`` holds the
        Ant-v5 info entries and ``unstable`` says the step blew up (:mod:`~pz_faultyrobots.stability`:
        a MuJoCo divergence warning, a non-finite state, or an implausible velocity, the torso's
        measured speed included). This is the
        hot path: every expression below reproduces Ant-v5's arithmetic (same operations, same
        order, so the same bits) with fewer temporaries.
        """
        model, data = self.model, self.data
        xpos = data.xpos
        x_before, y_before = xpos[self.main_body, 0], xpos[self.main_body, 1]
        data.ctrl[:] = applied
        mujoco.mj_step(model, data, nstep=self.frame_skip)
        mujoco.mj_rnePostConstraint(model, data)
        dt = self.dt
        x_velocity = (xpos[self.main_body, 0] - x_before) / dt
        y_velocity = (xpos[self.main_body, 1] - y_before) / dt

        qpos, qvel = data.qpos, data.qvel
        contact_forces = self._clipped
        np.maximum(data.cfrc_ext, self.contact_force_range[0], out=contact_forces)
        np.minimum(contact_forces, self.contact_force_range[1], out=contact_forces)
        if self.include_cfrc_ext:
            observation = np.concatenate((qpos[self._qpos_start:], qvel, contact_forces[1:].ravel()))
        else:
            observation = np.concatenate((qpos[self._qpos_start:], qvel))
        planar = qpos[0:2]
        finite = bool(np.isfinite(observation).all()) and math.isfinite(planar[0]) and math.isfinite(planar[1])
        low, high = self.healthy_z_range
        healthy = finite and low <= qpos[2] <= high
        forward_reward = x_velocity * self.forward_reward_weight
        healthy_reward = healthy * self.healthy_reward_weight
        ctrl_cost = self.ctrl_cost_weight * np.square(applied).sum()
        contact_cost = self.contact_cost_weight * np.square(contact_forces).sum()
        # Same association as Ant-v5, so the sum is bit-for-bit its reward.
        reward = float((forward_reward + healthy_reward) - (ctrl_cost + contact_cost))
        terms = {
            "x_position": float(planar[0]),
            "y_position": float(planar[1]),
            "distance_from_origin": math.sqrt(planar.dot(planar)),  # = np.linalg.norm(ord=2)
            "x_velocity": float(x_velocity),
            "y_velocity": float(y_velocity),
            "reward_forward": float(forward_reward),
            "reward_ctrl": float(-ctrl_cost),
            "reward_contact": float(-contact_cost),
            "reward_survive": float(healthy_reward),
        }
        unstable = self.blew_up(x_velocity, y_velocity) or not finite or not math.isfinite(reward)
        return observation, reward, terms, not healthy, unstable

    def reset_terms(self) -> dict[str, float]:
        """The info entries at reset: positions as Ant-v5, velocities and rewards 0."""
        qpos = self.data.qpos
        return {
            "x_position": float(qpos[0]),
            "y_position": float(qpos[1]),
            "distance_from_origin": float(np.linalg.norm(qpos[0:2], ord=2)),
            "x_velocity": 0.0,
            "y_velocity": 0.0,
            "reward_forward": 0.0,
            "reward_ctrl": 0.0,
            "reward_contact": 0.0,
            "reward_survive": 0.0,
        }
