"""The faulty ant on MuJoCo Warp (``make_batched(..., backend="warp")``), on the CPU at a few copies,
against the C backend: the same physics within float32 tolerances, the same fault rules as
:class:`~pz_faultyrobots.faults.FaultInjector`, the same episode statistics, the same face.

Warp compiles its kernels on the first use (25-90 s, cached in ``~/.cache/warp``): the envs are
made once per module."""

import numpy as np
import pytest

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is not installed (pip install -e '.[warp]')")
torch = pytest.importorskip("torch")

import pz_faultyrobots  # noqa: E402
from pz_faultyrobots.faults import FaultInjector, parse_faults  # noqa: E402
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2  # noqa: E402

#: one worker runs the module (``-n 2 --dist loadgroup``): the kernels compile once, the envs are shared
pytestmark = pytest.mark.xdist_group("warp")

N = 4
KW = {"partition": "4x2", **PAPER_R2}
#: the C and the Warp step agree to this, absolutely, from the same state (float32 against float64,
#: two implementations of MuJoCo's solver; measured 1e-6 to 1e-3 over the first 20 steps)
ATOL = 2e-3


@pytest.fixture(scope="module")
def pair():
    c = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=N, **KW)
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=N, backend="warp", device="cpu", **KW)
    return c, w


def c_state(c):
    datas = [c.env_at(i).physics.data for i in range(c.num_envs)]
    main = c.env_at(0).physics.main_body
    return (np.stack([d.qpos for d in datas]), np.stack([d.qvel for d in datas]),
            np.stack([d.xpos[main, :2] for d in datas]))


def test_the_first_steps_from_the_same_reset_states_agree(pair):
    """From the C backend's reset states, 15 steps of the same random actions (the ant falls, lands
    and kicks: contacts come and go) give the same observations, rewards, reward terms and ends."""
    c, w = pair
    c.set_faults(None)
    w.set_faults(None)
    co, _ = c.reset(seed=0)
    w.reset(seed=0)
    qpos, qvel, _ = c_state(c)
    w.set_physics_state(qpos, qvel, step_counts=np.zeros(N, dtype=int))
    np.testing.assert_allclose(w.state().numpy(), c.state(), atol=1e-6)
    rng = np.random.default_rng(1)
    contacts = 0
    for _ in range(15):
        actions = rng.uniform(-1, 1, (N, 4, 2)).astype(np.float32)
        co, cr, cte, ctr, ci = c.step(actions)
        wo, wr, wte, wtr, wi = w.step(torch.as_tensor(actions))
        contacts += sum(c.env_at(i).physics.data.ncon for i in range(N))
        np.testing.assert_allclose(wo.numpy(), co, atol=ATOL)
        np.testing.assert_allclose(wr.numpy(), cr, atol=ATOL)
        for key in ("x_position", "x_velocity", "reward_forward", "reward_ctrl", "reward_survive"):
            np.testing.assert_allclose(wi[key].numpy(), ci[key], atol=ATOL, err_msg=key)
        assert (wte.numpy() == cte).all() and (wtr.numpy() == ctr).all()
    assert contacts > 0  # the steps compared include contact with the floor


def test_one_step_from_mid_episode_states_agrees(pair):
    """States the C backend reached after 40 steps (legs on the floor), copied into the Warp
    backend with the torso's lagged position: one step of the same actions gives the same result."""
    c, w = pair
    c.set_faults(None)
    w.set_faults(None)
    c.reset(seed=5)
    w.reset(seed=5)
    rng = np.random.default_rng(2)
    for _ in range(40):
        c.step(rng.uniform(-1, 1, (N, 4, 2)).astype(np.float32))
    qpos, qvel, xy = c_state(c)
    w.set_physics_state(qpos, qvel, step_counts=c.step_counts, main_xy=xy)
    actions = rng.uniform(-1, 1, (N, 4, 2)).astype(np.float32)
    co, cr, _, _, ci = c.step(actions)
    wo, wr, _, _, wi = w.step(torch.as_tensor(actions))
    np.testing.assert_allclose(wo.numpy(), co, atol=ATOL)
    np.testing.assert_allclose(wr.numpy(), cr, atol=ATOL)
    np.testing.assert_allclose(wi["x_velocity"].numpy(), ci["x_velocity"], atol=ATOL)


def test_ant_v5s_own_reward_and_contact_forces_agree():
    """Ant-v5's defaults (no preset): the control and contact costs charged, the clipped contact
    forces observed (``mj_rnePostConstraint`` on the device), the control cost of the control the
    faults leave; actions beyond the control range, clipped as the C backend clips them."""
    n = 3
    kw = {"partition": "4x2", "faults": ["inverted(leg_2, start_step=4)", "dead(leg_1)"]}  # charged: the applied control
    c = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, **kw)
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, backend="warp", device="cpu", **kw)
    c.reset(seed=3)
    w.reset(seed=3)
    qpos, qvel, _ = c_state(c)
    w.set_physics_state(qpos, qvel, step_counts=np.zeros(n, dtype=int))
    rng = np.random.default_rng(6)
    charged = 0.0
    for _ in range(12):
        actions = rng.uniform(-2, 2, (n, 4, 2)).astype(np.float32)
        co, cr, _, _, ci = c.step(actions)
        wo, wr, _, _, wi = w.step(torch.as_tensor(actions))
        np.testing.assert_allclose(wo.numpy(), co, atol=5 * ATOL, rtol=1e-3)  # contact forces are large numbers
        np.testing.assert_allclose(wr.numpy(), cr, atol=ATOL)
        for key in ("reward_ctrl", "reward_contact"):
            np.testing.assert_allclose(wi[key].numpy(), ci[key], atol=ATOL, err_msg=key)
        charged += float(np.abs(ci["reward_contact"]).sum())
    assert charged > 0 and w.obs_size == c.obs_size


# -- the fault model, rule by rule, against FaultInjector -------------------------------------------
DETERMINISTIC = ["dead(leg_1, start_step=2, end_step=7)", "stuck(leg_2, start_step=3)", "weak(leg_3, magnitude=0.3)",
                 "delay(leg_4, magnitude=2, start_step=1)", "inverted(leg_1, start_step=5)",
                 "weak(leg_1, magnitude=0.5, start_step=4)", "sensor_dropout(leg_2, start_step=2, end_step=6)",
                 # leg_3 dark at the step its readings freeze: they freeze at the true readings
                 "sensor_dropout(leg_3, start_step=3, end_step=5)", "sensor_stuck(leg_3, start_step=3)"]


def reference_injector(w, faults):
    physics = w._template.physics
    injector = FaultInjector(w._targets, physics.ctrl_low, physics.ctrl_high, parse_faults(faults))
    injector.seed(np.random.default_rng(0))
    injector.begin_episode()
    return injector


def test_each_fault_kind_acts_as_the_fault_injector_does(pair):
    """Every deterministic kind, windows and composition (two faults on leg_1, the stuck value
    frozen at the last applied control, the delay's history from the episode's start), on
    controls, readings, fault masks and health values, step after step."""
    _, w = pair
    w.set_faults(DETERMINISTIC)
    w.reset(seed=0)
    injector = reference_injector(w, DETERMINISTIC)
    rng = np.random.default_rng(3)
    for t in range(10):
        w._t[:] = t
        command = rng.uniform(-1, 1, (N, w.nu))
        expected = injector.apply_controls(command[0], t)  # every copy drew the same faults
        applied = w._apply_controls(torch.as_tensor(command, dtype=torch.float32))
        w._applied = applied
        np.testing.assert_allclose(applied[0].numpy(), expected, atol=1e-6, err_msg=f"controls at t={t}")
        readings = rng.normal(size=(N, w._n_readings))
        seen = w._apply_readings(torch.as_tensor(readings, dtype=torch.float32))
        np.testing.assert_allclose(seen[0].numpy(), injector.apply_readings(readings[0], t), atol=1e-6,
                                   err_msg=f"readings at t={t}")
        mask, health = w._mask_and_health()
        ref_mask, ref_health = injector.mask_and_health(t)
        np.testing.assert_allclose(mask[0].numpy(), ref_mask, err_msg=f"mask at t={t}")
        np.testing.assert_allclose(health[0].numpy(), ref_health, atol=1e-7, err_msg=f"health at t={t}")
    w.set_faults(None)


def test_a_dead_leg_in_the_physics_matches_the_c_backend(pair):
    c, w = pair
    faults = ["dead(leg_1, start_step=2)", "sensor_dropout(leg_2, start_step=1)"]
    c.set_faults(faults)
    w.set_faults(faults)
    c.reset(seed=0)
    w.reset(seed=0)
    qpos, qvel, _ = c_state(c)
    w.set_physics_state(qpos, qvel, step_counts=np.zeros(N, dtype=int))
    rng = np.random.default_rng(4)
    for _ in range(6):
        actions = rng.uniform(-1, 1, (N, 4, 2)).astype(np.float32)
        co, cr, _, _, ci = c.step(actions)
        wo, wr, _, _, wi = w.step(torch.as_tensor(actions))
        np.testing.assert_allclose(wo.numpy(), co, atol=ATOL)
        np.testing.assert_allclose(wr.numpy(), cr, atol=ATOL)
        np.testing.assert_array_equal(wi["fault_mask"].numpy(), ci["fault_mask"])
    assert wi["fault_mask"][:, 0].all() and wi["fault_mask"][:, 1].all()  # leg_1 dead, leg_2's sensors dark
    c.set_faults(None)
    w.set_faults(None)


def test_random_faults_draw_at_their_probability_and_candidates_evenly():
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2000, backend="warp", device="cpu", **KW,
                                     faults=["dead(leg_1|leg_2|leg_3|leg_4, probability=0.3)",
                                             "noisy(leg_1, magnitude=0.2)", "sensor_noise(leg_2, magnitude=0.5)"])
    w.reset(seed=0)
    drawn = w._drawn[:, 0].numpy()
    assert abs(drawn.mean() - 0.3) < 0.04
    legs = w._act_mask[:, 0].numpy()[drawn].reshape(-1, 4, 2).any(axis=2).argmax(axis=1)
    assert np.all(np.abs(np.bincount(legs, minlength=4) / len(legs) - 0.25) < 0.05)
    # noise: N(0, magnitude^2) on the targeted entries only, the control clipped to its range
    command = torch.zeros(2000, w.nu)
    applied = w._apply_controls(command)
    leg_1 = w._candidate_act[1, 0]
    noise = applied[:, leg_1].numpy()
    assert abs(noise.std() - 0.2) < 0.01 and (applied[:, ~leg_1] == 0).all()
    readings = torch.zeros(2000, w._n_readings)
    seen = w._apply_readings(readings)
    leg_2 = w._candidate_read[2, 0]
    assert abs(seen[:, leg_2].std().item() - 0.5) < 0.02 and (seen[:, ~leg_2] == 0).all()
    big = w._apply_controls(torch.full((2000, w.nu), 0.99))
    assert big.max().item() <= 1.0  # clipped to the control range


def test_episode_statistics_over_100_steps_agree_with_the_c_backend():
    """Open-loop sine gaits, 100 steps, 8 copies per backend: float32 against float64 parts the
    trajectories, so what must agree is the distribution: the mean reward and torso height per copy."""
    n = 8
    kw = {**KW, "max_cycles": 100}
    c = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, **kw)
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, backend="warp", device="cpu", **kw)
    c.reset(seed=0)
    w.reset(seed=0)
    phase = np.random.default_rng(5).uniform(0, 2 * np.pi, (n, 4, 2))
    rewards = {"c": [], "w": []}
    heights = {"c": [], "w": []}
    for t in range(100):
        actions = np.sin(0.6 * t + phase).astype(np.float32)
        _, cr, _, _, ci = c.step(actions)
        _, wr, _, _, wi = w.step(torch.as_tensor(actions))
        rewards["c"].append(cr[:, 0])
        rewards["w"].append(wr[:, 0].numpy())
        heights["c"].append(c._qpos[:, 2].copy())
        heights["w"].append(w._qpos[:, 2].numpy().copy())
    for stats in (rewards, heights):
        per_copy = {k: np.mean(v, axis=0) for k, v in stats.items()}  # (copies,)
        spread = np.sqrt(per_copy["c"].var() / n + per_copy["w"].var() / n) + 1e-3
        assert abs(per_copy["c"].mean() - per_copy["w"].mean()) < 4 * spread, per_copy
    assert wi["_final"].all()  # the 100th step ended every episode (max_cycles)


def test_copies_reset_themselves_with_their_final_observation():
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, backend="warp", device="cpu",
                                     **{**KW, "max_cycles": 4}, faults=["dead(leg_1, start_episode=1)"])
    first, _ = w.reset(seed=0)
    assert w.episodes.tolist() == [0, 0, 0] and not w._drawn.any()
    for t in range(4):
        obs, rewards, terminations, truncations, infos = w.step(torch.zeros(3, 4, 2))
    assert truncations.all() and not terminations.any() and infos["_final"].all()
    assert w.episodes.tolist() == [1, 1, 1] and w.step_counts.tolist() == [0, 0, 0]
    assert w._drawn[:, 0].all()  # episode 1: the leg is dead
    assert not torch.equal(infos["final_obs"], obs)  # the last observation of the ended episode, kept
    assert (infos["x_velocity"] == 0).all() and (infos["fault_mask"][:, 0] == 1).all()  # the new episode's
    np.testing.assert_allclose(w.state().numpy()[:, -14:], 0.0, atol=0.5)  # fresh velocities: noise of 0.1


def test_set_faults_redraws_the_chosen_copies_and_keeps_the_others():
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=3, backend="warp", device="cpu", **KW,
                                     faults=["stuck(leg_1, start_step=1)"])
    w.reset(seed=0)
    w.step(torch.full((3, 4, 2), 0.5))
    w.step(torch.full((3, 4, 2), -0.5))  # stuck from step 1: frozen at 0.5
    w.set_faults(["weak(leg_2)"], copies=[2])
    assert w.faults(0) == w.faults(1) != w.faults(2)
    applied = w._apply_controls(torch.zeros(3, w.nu))
    leg_1, leg_2 = w._candidate_act[0, 0], w._candidate_act[w._n_faults - 1, 0]
    assert torch.allclose(applied[:2][:, leg_1], torch.tensor(0.5))  # still stuck where it was
    assert (applied[2] == 0).all() and w._drawn[2].sum() == 1 and w._act_mask[2, -1].equal(leg_2)
    with pytest.raises(ValueError, match="valid"):
        w.set_faults(["dead(leg_9)"])
    assert w.faults(0) == parse_faults(["stuck(leg_1, start_step=1)"])  # all or nothing


@pytest.mark.parametrize("kwargs, error, match", [
    ({"backend": "jax"}, ValueError, "backend must be one of 'mujoco', 'warp'"),
    ({"backend": "warp", "threads": 2}, ValueError, "leave threads at 1"),
    ({"device": "cpu"}, ValueError, "device is the warp backend's"),
    ({"backend": "warp", "device": "tpu"}, ValueError, "device must be"),
    ({"backend": "warp", "device": "cuda"} if not torch.cuda.is_available() else {"backend": "bad"},
     ValueError, "no CUDA device here|backend must be"),
])
def test_bad_choices_are_one_clear_error(kwargs, error, match):
    with pytest.raises(error, match=match):
        pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=2, **KW, **kwargs)


def test_soccer_has_no_warp_backend_and_actions_are_checked(pair):
    with pytest.raises(ValueError, match="no MuJoCo Warp backend"):
        pz_faultyrobots.make_batched("soccer_twos-v0", num_envs=2, backend="warp", device="cpu")
    _, w = pair
    w.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4, 4, 2\)"):
        w.step(torch.zeros(4, 4, 3))
    with pytest.raises(TypeError, match="seed"):
        w.reset(seed=[0, 1, 2, 3])


def test_the_throughput_benchmark_runs_on_the_cpu(monkeypatch):
    import importlib.util
    import os
    import sys

    here = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")
    monkeypatch.syspath_prepend(here)
    spec = importlib.util.spec_from_file_location("warp_throughput", os.path.join(here, "warp_throughput.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    data = module.main(["--device", "cpu", "--copies", "2", "--c-copies", "2", "--steps", "2", "--warmup", "1",
                        "--train-copies", "2", "--train-rollouts", "1", "--n-steps", "3", "--no-write"])
    assert set(data["warp_over_best_c"]) == {"warp cpu, 2 copies"} and all(v > 0 for v in data["rates"].values())
    assert list(data["training"]) == ["happo on warp cpu, 2 copies"] and data["training"]["happo on warp cpu, 2 copies"] > 0
    assert sys.modules.get("warp") is not None
    # the experiment's estimate: the plan's env steps (healthy 4.5M; 2 legs x (3M + 1.5M) continued;
    # 2 legs x 4.5M from the start: 22.5M a seed) over the best measured training rate
    check = data["check"]  # the device's own check against C MuJoCo (Warp's CPU kernels here)
    assert check["passed"] and check["ends_agree"] and 0 < max(check["max_abs_obs"], check["max_abs_reward"]) <= 2e-3
    monkeypatch.setattr(module, "CHECK_ATOL", 1e-9)  # float32 against float64: the check can fail
    assert not module.check_against_c("cpu", copies=2, steps=3)["passed"]
    estimate = data["malfunction_paper_happo_10_seeds"]
    assert (estimate["trials"], estimate["env_steps"]) == (10 * 7, 10 * 22_500_000)
    rate = data["training"]["happo on warp cpu, 2 copies"]
    assert estimate["hours_at_measured_rate"] == pytest.approx(225_000_000 / rate / 3600)


def test_physical_faults_match_the_c_backend_world_by_world():
    """``mass``, ``friction`` and ``damping`` on different copies, each from a step: every world's
    model fields equal the C copy's model (float32), the healthy world's are untouched, and the
    trajectories agree for the first steps as the healthy ones do."""
    n = 4
    kw = {"partition": "4x2", **PAPER_R2}
    c = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, **kw)
    w = pz_faultyrobots.make_batched("faulty_ant-v0", num_envs=n, backend="warp", device="cpu", **kw)
    schedules = {0: ["mass(leg_1, magnitude=3, start_step=2)", "mass(leg_1, magnitude=0.5, start_step=4)"],
                 1: ["friction(leg_2, magnitude=0.2)"], 2: ["damping(leg_3, magnitude=5, end_step=6)"]}
    for copy, faults in schedules.items():
        c.set_faults(faults, copies=[copy])
        w.set_faults(faults, copies=[copy])
    c.reset(seed=0)
    w.reset(seed=0)
    qpos, qvel, _ = c_state(c)
    w.set_physics_state(qpos, qvel, step_counts=np.zeros(n, dtype=int))
    rng = np.random.default_rng(7)
    fields = ("body_mass", "body_inertia", "body_subtreemass", "geom_friction", "dof_damping")
    for step in range(10):
        for copy in range(n):
            model = c.env_at(copy).physics.model
            for name in fields:
                np.testing.assert_allclose(w._physical[name][copy].numpy(), getattr(model, name), rtol=1e-6,
                                           atol=1e-7, err_msg=f"{name} of copy {copy} at step {step}")
        actions = rng.uniform(-1, 1, (n, 4, 2)).astype(np.float32)
        co, cr, _, _, ci = c.step(actions)
        wo, wr, _, _, wi = w.step(torch.as_tensor(actions))
        if step < 8:
            np.testing.assert_allclose(wo.numpy(), co, atol=ATOL)
        np.testing.assert_array_equal(wi["fault_mask"].numpy(), ci["fault_mask"])
    healthy = c.env_at(3).physics.model
    assert w._physical["body_mass"][0, 3] == pytest.approx(1.5 * healthy.body_mass[3], rel=1e-6)  # 3 x 0.5
    assert not np.allclose(w._physical["geom_friction"][1].numpy(), healthy.geom_friction)
    np.testing.assert_allclose(w._physical["dof_damping"][2].numpy(), healthy.dof_damping, rtol=1e-6)  # window over
    mask, health = w._mask_and_health()
    assert (health == 1).all() and mask[1].sum() == 2  # leg_2 marked, its motors healthy
