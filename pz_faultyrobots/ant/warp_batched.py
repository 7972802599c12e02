"""The faulty ant on MuJoCo Warp: N copies on one device, physics and everything after it there.

::

    import torch
    import pz_faultyrobots

    envs = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=4096, backend="warp", device="cuda",
                                        partition="4x2", faults=["dead(leg_1, start_episode=3)"])
    observations, infos = envs.reset(seed=0)                  # torch, (4096, 4, 27) on the GPU
    actions = torch.zeros(4096, 4, 2, device="cuda")
    observations, rewards, terminations, truncations, infos = envs.step(actions)

The same face as the C batched env (:mod:`pz_faultyrobots.batched`: arrays ``(copies, agents,
...)``, copies that reset themselves with ``infos["_final"]``, ``infos["final_obs"]`` and
``infos["final_info"]``, ``set_faults(..., copies=)``), with **torch tensors on the env's device**
in and out. The copies' physics is one MuJoCo Warp ``Data`` of ``num_envs`` worlds
(``mujoco_warp.step`` × ``frame_skip``, then ``rne_postconstraint`` where the contact forces are
read); its state arrays are read and written as torch tensors over the same memory
(``warp.to_torch``: no copy, no round trip to the host), and Ant-v5's arithmetic, the health and
blow-up checks, the fault model and the agents' observations run as torch operations over all
copies at once, without a host synchronisation in ``step``.

**Faults** run on the device too: each schedule is compiled once into tables (per fault its kind,
magnitude, windows, probability and its candidates' actuator and reading masks), the draws of an
episode (which faults hit it, which candidate) are made for every copy that resets at once, and
each step applies the drawn faults in schedule order as masked tensor operations — the rules of
:class:`~pz_faultyrobots.faults.FaultInjector`, kind by kind (``dead``, ``stuck``, ``weak``,
``noisy``, ``delay``, ``inverted`` on the control; ``sensor_noise``, ``sensor_dropout``,
``sensor_stuck`` on the readings; the fault masks and health values) and the physical
perturbations: ``mass``, ``friction`` and ``damping`` write each world's own ``body_mass``,
``body_inertia``, ``body_subtreemass``, ``geom_friction`` and ``dof_damping`` (MuJoCo Warp's
per-world model fields) from the healthy values and the active factors at every step. The
contact priority that lets a slippery foot slip is one array for all worlds: it is raised for
every geom a target covers, which changes no healthy contact when all geoms share their contact
parameters (the Ant's do; another model's friction faults are refused in one line).

**What differs from the C backend, and why.** MuJoCo Warp computes in float32 (the C backend in
float64) with its own solver implementation, so one step from the same state agrees within float32
tolerances and trajectories part ways over an episode, as any two float precisions do; the tests
check one step against C MuJoCo from the same states, and episode statistics over 100 steps. The
random numbers (reset noise, fault draws, noise faults) come from one torch generator on the
device, seeded by ``reset(seed=)``: a seed reproduces the whole batch, but copy ``c`` is not the
single env seeded ``seed + c``. MuJoCo Warp keeps no warning counters, so a blow-up is caught by
the speed and finiteness checks alone (:mod:`pz_faultyrobots.stability`'s other two rules).

Needs the ``warp`` extra (``pip install "pz_faultyrobots[warp]"``: ``mujoco-warp`` and torch).
``device="cpu"`` runs Warp's kernels on the CPU (the tests do, at a few copies; the kernels compile
once, about 25–90 s, and are cached); a CUDA device is what the backend is for.
"""

from __future__ import annotations

import numpy as np

from pz_faultyrobots.arguments import check_int, shown
from pz_faultyrobots.batched import MAX_COPIES, check_copies
from pz_faultyrobots.faults import (
    ACTUATOR_KINDS,
    FAULT_KINDS,
    PHYSICAL_KINDS,
    check_targets,
    parse_faults,
)

#: The model's fields the physical perturbations change, each world's own on this backend (MuJoCo
#: Warp has no ``dof_M0``: it builds the mass matrix from the bodies' masses at every step).
_PHYSICAL_FIELDS = ("body_mass", "body_inertia", "body_subtreemass", "geom_friction", "dof_damping")

__all__ = ["WarpFaultyAnt"]

#: The Ant-v5 info terms, in the single env's order (as the C batched env).
TERMS = ("x_position", "y_position", "distance_from_origin", "x_velocity", "y_velocity",
         "reward_forward", "reward_ctrl", "reward_contact", "reward_survive")
_INFO_KEYS = TERMS + ("physics_unstable",)
_REWARD_COLUMNS = [j for j, term in enumerate(TERMS) if term.startswith("reward_")]
_KIND = {kind: i for i, kind in enumerate(FAULT_KINDS)}
_NO_END = np.iinfo(np.int64).max


def _import_backend():
    try:
        import mujoco_warp
        import torch
        import warp
    except ImportError as error:
        raise ImportError(f"backend='warp' needs MuJoCo Warp and torch ({error.name} is missing): "
                          "pip install 'pz_faultyrobots[warp]'") from None
    return warp, mujoco_warp, torch


class WarpFaultyAnt:
    """``num_envs`` faulty ants in one MuJoCo Warp ``Data`` on ``device`` (module docstring).

    Every keyword of :class:`~pz_faultyrobots.ant.faulty_ant.FaultyAntEnv` applies (checked by
    it), except ``render_mode``. ``nconmax`` and ``njmax`` size MuJoCo Warp's contact and
    constraint storage per world (the ant's contacts are its feet and legs on the floor: 32 and
    256 hold them with room to spare)."""

    def __init__(self, num_envs: int = 8, device: str | None = None, nconmax: int = 32, njmax: int = 256,
                 **env_kwargs):
        from pz_faultyrobots.ant.faulty_ant import FaultyAntEnv

        wp, mjw, torch = _import_backend()
        self._wp, self._mjw, self._torch = wp, mjw, torch
        self.num_envs = n = check_int("num_envs", num_envs, 1, MAX_COPIES)
        nconmax, njmax = check_int("nconmax", nconmax, 1, 4096), check_int("njmax", njmax, 1, 65536)
        if env_kwargs.get("render_mode") is not None:
            raise ValueError("a batched env does not render; make one copy with render_mode "
                             "(pz_faultyrobots.make('faulty_ant-v0', render_mode='rgb_array')) to watch it")
        env_kwargs.pop("render_mode", None)
        faults = env_kwargs.pop("faults", None)
        template = FaultyAntEnv(**env_kwargs)  # every argument checked here
        if template._obs_slices is not None:  # agents of different sizes: pad them
            env_kwargs = {**env_kwargs, "pad_observations": True}
            template = FaultyAntEnv(**env_kwargs)
        self.env_kwargs = dict(env_kwargs)
        self.device = self._torch_device(device)
        self._wp_device = "cpu" if self.device.type == "cpu" else f"cuda:{self.device.index or 0}"
        self._template = template
        self.possible_agents = list(template.possible_agents)
        self.agents = self.possible_agents
        self.observation_spaces, self.action_spaces = template.observation_spaces, template.action_spaces
        self.state_space, self.agent_groups = template.state_space, template.agent_groups
        self.observation_dtype = torch.float32
        self.obs_sizes = [len(template.agent_obs_index[a]) + (len(group) if template.fault_observation else 0)
                          for a, group in zip(self.possible_agents, template.partition)]
        self.act_sizes = list(template._act_sizes)
        self.obs_size, self.act_size = template._obs_table.shape[1], max(self.act_sizes)
        self.max_cycles = template.max_cycles
        self.closed, self._started = False, False

        physics = template.physics
        mjm = physics.model
        self.dt, self._frame_skip, self._main = physics.dt, physics.frame_skip, physics.main_body
        self._qs, self._cfrc = physics._qpos_start, physics.include_cfrc_ext
        self._weights = (physics.forward_reward_weight, physics.healthy_reward_weight,
                         physics.ctrl_cost_weight, physics.contact_cost_weight)
        self._z_range, self._force_range = physics.healthy_z_range, physics.contact_force_range
        self._terminate = physics.terminate_when_unhealthy
        self._max_speed = physics.blew_up.max_speed
        self._noise_scale = physics.reset_noise_scale
        #: whether a step needs the contact forces (mj_rnePostConstraint): observed or charged for
        self._needs_forces = self._cfrc or physics.contact_cost_weight != 0.0

        dev, f32 = self.device, torch.float32
        self._ctrl_low = torch.as_tensor(physics.ctrl_low, dtype=f32, device=dev)
        self._ctrl_high = torch.as_tensor(physics.ctrl_high, dtype=f32, device=dev)
        self._init_qpos = torch.as_tensor(physics.init_qpos, dtype=f32, device=dev)
        self._init_qvel = torch.as_tensor(physics.init_qvel, dtype=f32, device=dev)

        # -- index tables (as the C batched env's) ------------------------------------------------
        width = self.act_size
        flat_of_joint = np.concatenate([i * width + np.arange(k) for i, k in enumerate(self.act_sizes)])
        take = np.empty_like(flat_of_joint)
        take[template._act_index] = flat_of_joint
        self._act_take = torch.as_tensor(take, dtype=torch.long, device=dev)
        self._obs_table = torch.as_tensor(template._obs_table, dtype=torch.long, device=dev)
        nu = self.nu = mjm.nu
        self._n_readings = template.layout.obs_size
        self._fault_obs = template.fault_observation
        mask_table = np.full((len(self.possible_agents), width), nu, dtype=np.int64)  # column nu: a zero
        for i, index in enumerate(template._mask_index):
            mask_table[i, :len(index)] = index
        self._mask_table = torch.as_tensor(mask_table, device=dev)
        self._targets = template.injector.targets

        # -- the device's physics ----------------------------------------------------------------
        with wp.ScopedDevice(self._wp_device):  # the physical perturbations' fields are each world's own
            self._model = mjw.put_model(mjm, batch_sizes={name: n for name in _PHYSICAL_FIELDS})
            self._data = mjw.make_data(mjm, nworld=n, nconmax=nconmax, njmax=njmax)
        self._bind_physics(mjm)
        d = self._data
        self._qpos, self._qvel = wp.to_torch(d.qpos), wp.to_torch(d.qvel)
        self._ctrl, self._xpos = wp.to_torch(d.ctrl), wp.to_torch(d.xpos)
        self._cfrc_ext = wp.to_torch(d.cfrc_ext)

        # -- per-copy state on the device --------------------------------------------------------
        self._generator = torch.Generator(device=dev)
        self._generator.manual_seed(int(np.random.SeedSequence().generate_state(1)[0]))
        self._t = torch.zeros(n, dtype=torch.long, device=dev)
        self._episode = torch.full((n,), -1, dtype=torch.long, device=dev)
        self._xy = torch.zeros(n, 2, dtype=f32, device=dev)
        self._state = torch.zeros(n, self._n_readings, dtype=f32, device=dev)
        self._applied = torch.zeros(n, nu, dtype=f32, device=dev)
        self._schedules: list[tuple] = [()] * n  # each copy's schedule (host), compiled below
        self._compile(parse_faults(faults), list(range(n)))

    def _bind_physics(self, mjm) -> None:
        """The model's per-world physical fields as tensors, their healthy values, the subtree table
        (``body_subtreemass`` = the masses of each body's subtree, as ``mj_setConst`` sums them) and
        the contact priority that ``friction`` faults need."""
        wp, torch, dev = self._wp, self._torch, self.device
        m = self._model
        self._physical = {name: wp.to_torch(getattr(m, name)) for name in _PHYSICAL_FIELDS}
        self._healthy = {name: value[0].clone() for name, value in self._physical.items()}
        subtree = np.zeros((mjm.nbody, mjm.nbody), dtype=np.float32)  # [b, k]: k is in b's subtree
        for k in range(mjm.nbody):
            b = k
            while True:
                subtree[b, k] = 1.0
                if b == 0:
                    break
                b = int(mjm.body_parentid[b])
        self._subtree = torch.as_tensor(subtree, device=dev)
        # MuJoCo gives a contact the larger of its geoms' frictions; the C backend raises a faulty
        # foot's priority so that its own friction counts. The priority is one array for every world
        # here: it is raised for every geom a target covers, which leaves a healthy world's contacts
        # as they were exactly when every geom has the same contact parameters (the Ant's do).
        uniform = all(len(np.unique(np.asarray(getattr(mjm, name)).reshape(mjm.ngeom, -1), axis=0)) == 1
                      for name in ("geom_friction", "geom_condim", "geom_solref", "geom_solimp", "geom_priority"))
        self._friction_faults = uniform
        if uniform:
            geoms = np.unique(np.concatenate([t.geoms for t in self._targets.values()] + [np.zeros(0, np.intp)]))
            priority = wp.to_torch(m.geom_priority)
            priority[torch.as_tensor(geoms, dtype=torch.long, device=dev)] = int(mjm.geom_priority.max()) + 1

    def _apply_physics(self) -> None:
        """Each copy's physical fields for its step count now: the healthy values times the factors
        of its active physical faults (:meth:`FaultInjector.apply_physics`'s rule)."""
        if not self._physical_rows:
            return
        torch = self._torch
        active = self._active()
        n = self.num_envs
        factors = {}
        for part, size in (("body", self._healthy["body_mass"].shape[0]), ("geom", self._healthy["geom_friction"].shape[0]),
                           ("dof", self._healthy["dof_damping"].shape[0])):
            factors[part] = torch.ones(n, size, device=self.device)
        for f in self._physical_rows:
            kind = self._fault_kinds[f]
            part = {"mass": "body", "friction": "geom", "damping": "dof"}[kind]
            on = active[:, f, None] & self._part_mask[part][:, f]
            factors[part] = torch.where(on, factors[part] * self._magnitudes[f], factors[part])
        body, geom, dof = factors["body"], factors["geom"], factors["dof"]
        fields, healthy = self._physical, self._healthy
        mass = healthy["body_mass"] * body
        fields["body_mass"].copy_(mass)
        fields["body_inertia"].copy_(healthy["body_inertia"] * body[..., None])
        fields["body_subtreemass"].copy_(mass @ self._subtree.T)
        fields["geom_friction"].copy_(healthy["geom_friction"] * geom[..., None])
        fields["dof_damping"].copy_(healthy["dof_damping"] * dof)

    @staticmethod
    def _torch_device(device):
        import torch

        if device is None:
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        try:
            chosen = torch.device(device)
        except (RuntimeError, TypeError):
            raise ValueError(f"device must be 'cpu', 'cuda' or 'cuda:N', got {shown(device)}") from None
        if chosen.type not in ("cpu", "cuda"):
            raise ValueError(f"device must be 'cpu', 'cuda' or 'cuda:N' (MuJoCo Warp's devices), got {shown(device)}")
        if chosen.type == "cuda" and not torch.cuda.is_available():
            raise ValueError("device 'cuda' asked for, but torch sees no CUDA device here; use device='cpu'")
        return chosen

    # -- faults: compiled schedules ------------------------------------------------------------
    def _compile(self, schedule: tuple, copies: list[int]) -> None:
        """Give ``copies`` the schedule ``schedule`` and rebuild the fault tables: the union of the
        copies' distinct schedules, each copy owning its schedule's rows (in its order)."""
        if not self._friction_faults and any(f.kind == "friction" for f in schedule):
            raise ValueError("backend='warp' takes friction faults only on a model whose geoms share their contact "
                             "parameters (its contact priority is every world's); use backend='mujoco' for this one")
        check_targets(schedule, self._targets)
        previous = getattr(self, "_layout", None)
        kept = self._episode_state() if previous is not None else None
        for c in copies:
            self._schedules[c] = schedule
        torch, dev = self._torch, self.device
        distinct = list(dict.fromkeys(self._schedules))
        rows = [(s, f) for s in distinct for f in s]
        n, nu, r = self.num_envs, self.nu, self._n_readings
        count = len(rows)
        self._n_faults = count
        self._fault_kinds = [f.kind for _, f in rows]
        self._magnitudes = [float(f.magnitude) if f.magnitude is not None else 0.0 for _, f in rows]
        windows = np.array([[f.start_episode, _NO_END if f.end_episode is None else f.end_episode,
                             f.start_step, _NO_END if f.end_step is None else f.end_step]
                            for _, f in rows], dtype=np.int64).reshape(count, 4)
        self._windows = torch.as_tensor(windows, device=dev)
        self._probability = torch.as_tensor([float(f.probability) for _, f in rows], dtype=torch.float32, device=dev)
        most = max([len(f.candidates) for _, f in rows], default=1)
        self._n_candidates = torch.as_tensor([len(f.candidates) for _, f in rows], dtype=torch.long, device=dev)
        act = np.zeros((count, most, nu), dtype=bool)
        read = np.zeros((count, most, r), dtype=bool)
        sizes = {"body": self._healthy["body_mass"].shape[0], "geom": self._healthy["geom_friction"].shape[0],
                 "dof": self._healthy["dof_damping"].shape[0]}
        parts = {part: np.zeros((count, most, size), dtype=bool) for part, size in sizes.items()}
        for i, (_, f) in enumerate(rows):
            for k, name in enumerate(f.candidates):
                target = self._targets[name]
                act[i, k, target.actuators] = True
                read[i, k, target.readings] = True
                parts["body"][i, k, target.bodies] = True
                parts["geom"][i, k, target.geoms] = True
                parts["dof"][i, k, target.dofs] = True
        self._candidate_act = torch.as_tensor(act, device=dev)
        self._candidate_read = torch.as_tensor(read, device=dev)
        self._candidate_part = {part: torch.as_tensor(mask, device=dev) for part, mask in parts.items()}
        self._physical_rows = [i for i, (_, f) in enumerate(rows) if f.kind in PHYSICAL_KINDS]
        owner = np.zeros((n, count), dtype=bool)
        start = {}
        offset = 0
        for s in distinct:
            start[s] = offset
            offset += len(s)
        for c, sched in enumerate(self._schedules):
            owner[c, start[sched]:start[sched] + len(sched)] = True
        self._owner = torch.as_tensor(owner, device=dev)
        self._layout = start  # schedule -> its first row
        delays = [int(f.magnitude) for _, f in rows if f.kind == "delay"]
        self._history = torch.zeros(n, 1 + max(delays, default=0), nu, device=dev)
        # per copy and fault: drawn for this episode, its candidate's masks, frozen values
        self._drawn = torch.zeros(n, count, dtype=torch.bool, device=dev)
        self._act_mask = torch.zeros(n, count, nu, dtype=torch.bool, device=dev)
        self._read_mask = torch.zeros(n, count, r, dtype=torch.bool, device=dev)
        self._started_fault = torch.zeros(n, count, dtype=torch.bool, device=dev)
        self._frozen_ctrl = torch.zeros(n, count, nu, device=dev)
        self._frozen_read = torch.zeros(n, count, r, device=dev)
        self._weak = torch.as_tensor([f.kind == "weak" for _, f in rows], dtype=torch.bool, device=dev)
        # health: a weak motor's magnitude, 0 for the other motor and sensor kinds, 1 for the physical ones
        self._health_factor = torch.as_tensor([float(f.magnitude) if f.kind == "weak" else
                                               1.0 if f.kind in PHYSICAL_KINDS else 0.0 for _, f in rows],
                                              dtype=torch.float32, device=dev)
        self._part_mask = {part: torch.zeros(n, count, size, dtype=torch.bool, device=dev)
                           for part, size in sizes.items()}
        if kept is not None:  # the other copies keep their episode's draws, frozen values and histories
            self._restore_episode_state(kept, previous)
        if self._started:  # the running episodes of these copies are drawn again (as env.set_faults)
            chosen = torch.zeros(n, dtype=torch.bool, device=dev)
            chosen[copies] = True
            self._draw(chosen)
        self._apply_physics_or_heal()

    def _apply_physics_or_heal(self) -> None:
        """:meth:`_apply_physics`, or every world's healthy fields when no physical fault is left."""
        if self._physical_rows:
            self._apply_physics()
        else:
            for name, value in self._physical.items():
                value.copy_(self._healthy[name].expand_as(value))

    _EPISODE_FIELDS = ("_drawn", "_act_mask", "_read_mask", "_started_fault", "_frozen_ctrl", "_frozen_read")

    def _episode_state(self) -> dict:
        kept = {name: getattr(self, name) for name in self._EPISODE_FIELDS + ("_history",)}
        kept.update({f"part_{part}": mask for part, mask in self._part_mask.items()})
        return kept

    def _restore_episode_state(self, kept: dict, previous: dict) -> None:
        """Move each schedule's columns of ``kept`` (the tables before a recompile, laid out as
        ``previous``) to where the new tables hold that schedule."""
        for sched, old_start in previous.items():
            new_start = self._layout.get(sched)
            if new_start is None or not sched:
                continue
            old = slice(old_start, old_start + len(sched))
            new = slice(new_start, new_start + len(sched))
            for name in self._EPISODE_FIELDS:
                getattr(self, name)[:, new] = kept[name][:, old]
            for part, mask in self._part_mask.items():
                mask[:, new] = kept[f"part_{part}"][:, old]
        depth = min(kept["_history"].shape[1], self._history.shape[1])
        self._history[:, :depth] = kept["_history"][:, :depth]

    def _draw(self, rows) -> None:
        """Draw this episode's faults for the copies where ``rows`` (``(copies,)`` bool) is true."""
        if not self._n_faults:
            return
        torch, g = self._torch, self._generator
        n, count = self.num_envs, self._n_faults
        happens = torch.rand(n, count, generator=g, device=self.device) < self._probability
        pick = (torch.rand(n, count, generator=g, device=self.device) * self._n_candidates).long()
        pick = torch.minimum(pick, self._n_candidates - 1)
        episode = self._episode[:, None]
        window = (self._windows[:, 0] <= episode) & (episode < self._windows[:, 1])
        drawn = self._owner & happens & window
        faults = torch.arange(count, device=self.device)
        rows2 = rows[:, None]
        self._drawn = torch.where(rows2, drawn, self._drawn)
        self._act_mask = torch.where(rows2[..., None], self._candidate_act[faults, pick], self._act_mask)
        self._read_mask = torch.where(rows2[..., None], self._candidate_read[faults, pick], self._read_mask)
        for part, candidates in self._candidate_part.items():
            self._part_mask[part] = torch.where(rows2[..., None], candidates[faults, pick], self._part_mask[part])
        self._started_fault = self._started_fault & ~rows2

    def _active(self):
        """``(copies, faults)``: the drawn faults whose step window holds each copy's step count."""
        t = self._t[:, None]
        return self._drawn & (self._windows[:, 2] <= t) & (t < self._windows[:, 3])

    def _apply_controls(self, command):
        """The applied controls of the step about to be taken: ``command`` through each copy's
        active actuator faults, in schedule order (:meth:`FaultInjector.apply_controls`)."""
        torch = self._torch
        history = self._history
        if history.shape[1] > 1:
            self._history = history = torch.cat((command[:, None], history[:, :-1]), dim=1)
        applied = command
        if self._n_faults:
            active = self._active()
            for f, kind in enumerate(self._fault_kinds):
                if kind not in ACTUATOR_KINDS:
                    continue
                on = active[:, f]
                where = on[:, None] & self._act_mask[:, f]
                magnitude = self._magnitudes[f]
                if kind == "dead":
                    value = torch.zeros_like(applied)
                elif kind == "stuck":
                    first = on & ~self._started_fault[:, f]
                    self._frozen_ctrl[:, f] = torch.where(first[:, None], self._applied, self._frozen_ctrl[:, f])
                    self._started_fault[:, f] |= on
                    value = self._frozen_ctrl[:, f]
                elif kind == "weak":
                    value = applied * magnitude
                elif kind == "noisy":
                    noise = torch.randn(applied.shape, generator=self._generator, device=self.device) * magnitude
                    value = torch.clamp(applied + noise, self._ctrl_low, self._ctrl_high)
                elif kind == "delay":
                    value = history[:, int(magnitude)]
                else:  # inverted
                    value = -applied
                applied = torch.where(where, value, applied)
        return applied

    def _apply_readings(self, readings):
        """The readings the agents see now: ``readings`` through the active sensor faults."""
        if not self._n_faults:
            return readings
        torch = self._torch
        active = self._active()
        seen = readings
        for f, kind in enumerate(self._fault_kinds):
            if kind not in ("sensor_noise", "sensor_dropout", "sensor_stuck"):
                continue
            on = active[:, f]
            where = on[:, None] & self._read_mask[:, f]
            if kind == "sensor_noise":
                noise = torch.randn(readings.shape, generator=self._generator, device=self.device)
                value = seen + noise * self._magnitudes[f]
            elif kind == "sensor_dropout":
                value = torch.zeros_like(seen)
            else:  # sensor_stuck: the true readings when the fault began
                first = on & ~self._started_fault[:, f]
                self._frozen_read[:, f] = torch.where(first[:, None], readings, self._frozen_read[:, f])
                self._started_fault[:, f] |= on
                value = self._frozen_read[:, f]
            seen = torch.where(where, value, seen)
        return seen

    def _mask_and_health(self):
        """``(copies, nu)`` fault masks and health values now (:meth:`FaultInjector.mask_and_health`)."""
        torch = self._torch
        n = self.num_envs
        if not self._n_faults:
            return torch.zeros(n, self.nu, device=self.device), torch.ones(n, self.nu, device=self.device)
        acting = self._active()[..., None] & self._act_mask  # (copies, faults, nu)
        mask = acting.any(dim=1).float()
        factor = torch.where(acting, self._health_factor[None, :, None], torch.ones((), device=self.device))
        return mask, factor.prod(dim=1)

    # -- API ---------------------------------------------------------------------------------
    def reset(self, seed=None, options=None):
        """Start every copy's next episode. ``seed``: ``None`` or an int seeding the device's
        generator (every copy's reset noise and fault draws from then on). Returns
        ``(observations, infos)``."""
        self._check_usable()
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
                raise TypeError(f"seed must be None or an int >= 0 (backend='warp' seeds the whole batch with one "
                                f"int), got {shown(seed)}")
            if seed < 0:
                raise ValueError(f"seed must be None or an int >= 0, got {shown(seed)}")
            self._generator.manual_seed(int(seed))
        everyone = self._torch.ones(self.num_envs, dtype=self._torch.bool, device=self.device)
        self._reset_rows(everyone)
        self._started = True
        observations, mask = self._observe()
        return observations, self._reset_infos(mask)

    def step(self, actions):
        """Apply ``actions`` (``(copies, agents, act_size)``, a tensor or array) for one control
        step in every copy; ``(observations, rewards, terminations, truncations, infos)`` as
        tensors on the device, copies that ended already reset."""
        self._check_usable()
        if not self._started:
            raise RuntimeError("step() called before reset()")
        torch, wp = self._torch, self._wp
        command = self._command(actions)
        applied = self._applied = self._apply_controls(command)
        before = self._xy.clone()
        self._ctrl.copy_(applied)
        with wp.ScopedDevice(self._wp_device):
            for _ in range(self._frame_skip):
                self._mjw.step(self._model, self._data)
            if self._needs_forces:
                self._mjw.rne_postconstraint(self._model, self._data)
        self._t += 1
        n = self.num_envs
        qpos, qvel = self._qpos, self._qvel
        self._xy = xy = self._xpos[:, self._main, :2].clone()

        # -- Ant-v5's step (faulty_ant_base.AntPhysics.step), every copy at once ------------------
        velocity = (xy - before) / self.dt
        low, high = self._force_range
        clipped = torch.clamp(self._cfrc_ext, low, high) if self._needs_forces else None
        parts = [qpos[:, self._qs:], qvel]
        if self._cfrc:
            parts.append(clipped[:, 1:].reshape(n, -1))
        state = torch.cat(parts, dim=1)
        finite = torch.isfinite(state).all(dim=1) & torch.isfinite(qpos[:, :2]).all(dim=1)
        z = qpos[:, 2]
        healthy = finite & (self._z_range[0] <= z) & (z <= self._z_range[1])
        forward_weight, healthy_weight, ctrl_weight, contact_weight = self._weights
        forward_reward = velocity[:, 0] * forward_weight
        ctrl_cost = ctrl_weight * applied.square().sum(dim=1)
        contact_cost = (contact_weight * clipped.square().reshape(n, -1).sum(dim=1) if clipped is not None
                        else torch.zeros(n, device=self.device))
        healthy_reward = healthy.float() * healthy_weight
        reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)
        planar = qpos[:, :2]
        terms = torch.stack([planar[:, 0], planar[:, 1], planar.square().sum(dim=1).sqrt(), velocity[:, 0],
                             velocity[:, 1], forward_reward, -ctrl_cost, -contact_cost, healthy_reward,
                             torch.zeros(n, device=self.device)], dim=1)

        # -- blow-ups: the speed and finiteness rules of stability.BlowUpDetector -------------------
        calm = ((qvel.square().sum(dim=1) <= self._max_speed ** 2) & torch.isfinite(qpos).all(dim=1)
                & (velocity.abs() <= self._max_speed).all(dim=1))
        unstable = ~calm | ~finite | ~torch.isfinite(reward)
        terms[:, -1] = unstable.float()
        state = torch.where(unstable[:, None], torch.nan_to_num(state, nan=0.0, posinf=0.0, neginf=0.0), state)
        reward = torch.where(unstable, torch.zeros((), device=self.device), reward)
        zeroed = terms.clone()
        zeroed[:, _REWARD_COLUMNS] = 0.0
        zeroed = torch.nan_to_num(zeroed, nan=0.0, posinf=0.0, neginf=0.0)
        terms = torch.where(unstable[:, None], zeroed, terms)
        self._state = state
        terminated = unstable | (~healthy & self._terminate)
        truncated = self._t >= self.max_cycles

        observations, mask = self._observe()
        infos = self._terms_infos(terms, mask)
        done = terminated | truncated
        final_info = dict(infos)
        final_info["state"] = state
        infos["final_obs"] = observations
        infos["final_info"] = final_info
        # copies that ended start their next episode (Gymnasium's same-step autoreset)
        self._reset_rows(done)
        new_observations, new_mask = self._observe()
        observations = torch.where(done[:, None, None], new_observations, observations)
        reset_infos = self._reset_infos(new_mask)
        infos = {key: torch.where(done.view(-1, *([1] * (value.dim() - 1))), reset_infos[key], value)
                 if key in reset_infos else value for key, value in infos.items()}
        infos["_final"] = done
        agents = len(self.possible_agents)
        rewards = reward[:, None].expand(n, agents)
        return observations, rewards, terminated[:, None].expand(n, agents), truncated[:, None].expand(n, agents), infos

    def state(self):
        """``(copies, state_size)``: each copy's true state (the Ant-v5 observation)."""
        return self._state

    def set_physics_state(self, qpos, qvel, step_counts=None, main_xy=None) -> None:
        """Put every copy in the physical state ``qpos`` ``(copies, nq)``, ``qvel`` ``(copies, nv)``
        (arrays or tensors; e.g. states of the C backend), as a reset leaves it (its derived
        quantities recomputed by the next step), with ``step_counts`` ``(copies,)`` steps taken in
        the running episodes (default: unchanged). ``main_xy`` ``(copies, 2)``: the torso's x, y that
        the next step's velocity is measured from (default: ``qpos``'s, as after a reset; after a
        step MuJoCo's ``xpos`` lags ``qpos`` by the last substep, and Ant-v5 measures from it). The
        observations of :meth:`state` follow."""
        torch, n = self._torch, self.num_envs
        qpos = torch.as_tensor(np.asarray(qpos) if not isinstance(qpos, torch.Tensor) else qpos)
        qvel = torch.as_tensor(np.asarray(qvel) if not isinstance(qvel, torch.Tensor) else qvel)
        if tuple(qpos.shape) != tuple(self._qpos.shape) or tuple(qvel.shape) != tuple(self._qvel.shape):
            raise ValueError(f"qpos and qvel must have shapes {tuple(self._qpos.shape)} and {tuple(self._qvel.shape)} "
                             f"(copies, nq) and (copies, nv), got {tuple(qpos.shape)} and {tuple(qvel.shape)}")
        self._qpos.copy_(qpos.to(self._qpos))
        self._qvel.copy_(qvel.to(self._qvel))
        if main_xy is None:
            self._xy = self._qpos[:, :2].clone()
        else:
            xy = torch.as_tensor(np.asarray(main_xy) if not isinstance(main_xy, torch.Tensor) else main_xy)
            if tuple(xy.shape) != (n, 2):
                raise ValueError(f"main_xy must have shape ({n}, 2), got {tuple(xy.shape)}")
            self._xy = xy.to(self._xy).clone()
        parts = [self._qpos[:, self._qs:], self._qvel]
        if self._cfrc:
            parts.append(torch.zeros(n, self._cfrc_ext[:, 1:].numel() // n, device=self.device))
        self._state = torch.cat(parts, dim=1)
        if step_counts is not None:
            counts = torch.as_tensor(np.asarray(step_counts), dtype=torch.long).to(self.device)
            if tuple(counts.shape) != (n,) or bool((counts < 0).any()):
                raise ValueError(f"step_counts must be {n} ints >= 0, got {tuple(counts.shape)}")
            self._t = counts.clone()

    def get_resume_state(self) -> dict:
        """The device generator's state and every copy's episode count (what a resumed run needs
        for its next reset to go on as this one would have)."""
        return {"backend": "warp", "generator": self._generator.get_state(), "episodes": self._episode.cpu().clone()}

    def set_resume_state(self, state: dict) -> None:
        """Restore :meth:`get_resume_state`'s streams and counts for the next ``reset()`` (then
        needed before a step); a state of another backend (a C run's copies) is refused."""
        torch = self._torch
        if not isinstance(state, dict) or state.get("backend") != "warp":
            raise ValueError("not a resume state of the warp backend (the C backend's copies keep other streams)")
        episodes = torch.as_tensor(state["episodes"], dtype=torch.long)
        if tuple(episodes.shape) != (self.num_envs,):
            raise ValueError(f"the resume state holds {tuple(episodes.shape)} episode counts; this env has "
                             f"{self.num_envs} copies")
        self._generator.set_state(torch.as_tensor(state["generator"], dtype=torch.uint8).cpu())
        self._episode = episodes.to(self.device)
        self._started = False

    def set_faults(self, faults, copies=None) -> None:
        """Replace the fault schedule of ``copies`` (default: every copy); the running episodes of
        those copies are drawn again. All or nothing: checked before any copy changes."""
        self._check_usable()
        chosen = self._copies(copies)
        schedules = list(self._schedules)
        try:
            self._compile(parse_faults(faults), chosen)
        except BaseException:
            self._schedules = schedules
            raise

    def faults(self, copy: int = 0):
        """The fault schedule of copy ``copy`` (a tuple of ``Fault``)."""
        return self._schedules[self._copies(copy)[0]]

    @property
    def episodes(self):
        """Each copy's episode number (0 for its first; -1 before ``reset()``), on the device."""
        return self._episode.clone()

    @property
    def step_counts(self):
        """Steps taken in each copy's current episode, on the device."""
        return self._t.clone()

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def close(self) -> None:
        """Release the device's arrays. Idempotent."""
        self.closed = True
        self._model = self._data = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __len__(self) -> int:
        return self.num_envs

    # -- pieces --------------------------------------------------------------------------------
    def _check_usable(self) -> None:
        if self.closed:
            raise RuntimeError("this batched env is closed; make a new one")

    def _copies(self, copies) -> list[int]:
        return check_copies(copies, self.num_envs)

    def _command(self, actions):
        """``(copies, agents, act_size)`` actions as ``(copies, nu)`` float32 commands on the
        device in ``data.ctrl`` order, clipped to the control range; a clear error for a wrong
        shape or type. (Non-finite actions are not checked: that would synchronise with the host
        at every step; a NaN action makes its copy's physics blow up and end its episode.)"""
        torch = self._torch
        if not isinstance(actions, torch.Tensor):
            try:
                actions = torch.as_tensor(np.asarray(actions))
            except (TypeError, ValueError, RuntimeError):
                raise TypeError(f"actions must be a tensor or array of real numbers, got {type(actions).__name__}") from None
        expected = (self.num_envs, len(self.possible_agents), self.act_size)
        if actions.dtype == torch.bool or actions.is_complex():
            raise TypeError(f"actions must be real numbers, got dtype {actions.dtype}")
        if tuple(actions.shape) != expected:
            raise ValueError(f"actions must have shape {expected} (copies, agents, actuators), got {tuple(actions.shape)}")
        command = actions.to(device=self.device, dtype=torch.float32).reshape(self.num_envs, -1)[:, self._act_take]
        return torch.clamp(command, self._ctrl_low, self._ctrl_high)

    def _observe(self):
        """``(copies, agents, obs_size)`` observations now, and the ``(copies, nu)`` fault masks."""
        torch = self._torch
        readings = self._apply_readings(self._state)
        mask, health = self._mask_and_health()
        parts = [readings] + ([health] if self._fault_obs else []) + [torch.zeros(self.num_envs, 1, device=self.device)]
        source = torch.cat(parts, dim=1)
        return source[:, self._obs_table], mask

    def _terms_infos(self, terms, mask) -> dict:
        n, agents = self.num_envs, len(self.possible_agents)
        infos = {key: terms[:, None, j].expand(n, agents) for j, key in enumerate(_INFO_KEYS)}
        padded = self._torch.cat((mask, self._torch.zeros(n, 1, device=self.device)), dim=1)
        infos["fault_mask"] = padded[:, self._mask_table]
        return infos

    def _reset_infos(self, mask) -> dict:
        torch = self._torch
        planar = self._qpos[:, :2]
        terms = torch.zeros(self.num_envs, len(_INFO_KEYS), device=self.device)
        terms[:, 0:2] = planar
        terms[:, 2] = planar.square().sum(dim=1).sqrt()
        return self._terms_infos(terms, mask)

    def _reset_rows(self, rows) -> None:
        """Start the next episode of the copies where ``rows`` is true, as ``AntPhysics.reset``:
        the model's defaults, uniform noise on ``qpos``, Gaussian noise on ``qvel``; their fault
        draws, histories and step counts. Every copy's random numbers are drawn (one kernel each,
        no host synchronisation); only the chosen copies take them."""
        torch, wp, g = self._torch, self._wp, self._generator
        n, scale = self.num_envs, self._noise_scale
        with wp.ScopedDevice(self._wp_device):
            self._mjw.reset_data(self._model, self._data, reset=wp.from_torch(rows.contiguous()))
        nq, nv = self._qpos.shape[1], self._qvel.shape[1]
        qpos = self._init_qpos + (torch.rand(n, nq, generator=g, device=self.device) * 2 - 1) * scale
        qvel = self._init_qvel + scale * torch.randn(n, nv, generator=g, device=self.device)
        column = rows[:, None]
        self._qpos.copy_(torch.where(column, qpos, self._qpos))
        self._qvel.copy_(torch.where(column, qvel, self._qvel))
        self._ctrl.copy_(torch.where(column, torch.zeros((), device=self.device), self._ctrl))
        self._cfrc_ext.copy_(torch.where(rows[:, None, None], torch.zeros((), device=self.device), self._cfrc_ext))
        self._xy = torch.where(column, self._qpos[:, :2], self._xy)  # the torso's xpos is its free joint's qpos
        parts = [self._qpos[:, self._qs:], self._qvel]
        if self._cfrc:
            parts.append(torch.zeros(n, self._cfrc_ext[:, 1:].numel() // n, device=self.device))
        self._state = torch.where(column, torch.cat(parts, dim=1), self._state)
        self._t = torch.where(rows, torch.zeros((), dtype=torch.long, device=self.device), self._t)
        self._episode = self._episode + rows.long()
        self._applied = torch.where(column, torch.zeros((), device=self.device), self._applied)
        self._history = torch.where(rows[:, None, None], torch.zeros((), device=self.device), self._history)
        self._draw(rows)
        self._apply_physics()  # every step runs this (rows may be none): the fields of the next step
