"""Behaviour cloning of the scripted soccer team: demonstrations, and a policy warm start.

A self-play run on soccer twos can start from a policy that imitates the tournament's scripted
team (:func:`pz_faultyrobots.soccer.scripted.scripted_team`) instead of from random weights
(``SelfPlayConfig.demo_games``). The scripted players read the true positions from the physics;
the clone sees only its slot's observation, so it learns a policy it can run, and reinforcement
learning then takes it from there. This is the warm start of AlphaStar's and AlphaGo's
supervised stage and of "learning by cheating" (Chen et al. 2019, a privileged teacher, a
student on observations), here with the scripted heuristics as the teacher.

* :func:`collect` plays ``games`` games with the learner's agents played by the scripted team,
  against the scripted team (every other game) and the random team, and records each scripted
  player's observation as its slot sees it (:class:`~pz_faultyrobots.wrappers.sb3.SlotLayout`:
  padding, agent indicator) with the action it chose. The opponents' scripted players are
  demonstrations too (team-relative observations: purple's striker is a striker), laid out like
  the slot of their role. With ``noise`` ε every player's executed action is a uniformly random
  one with probability ε while its label stays the teacher's: DART's noise injection (Laskey et
  al. 2017), so the data covers the states a slightly wrong clone drifts into.
* :func:`clone` fits an SB3 policy's action distribution to them (maximum likelihood, Adam; the
  value network too when given :func:`discounted_returns`, else untouched); :func:`clone_learner` fits the actors of MADDPG or MAAC (their
  ``demo_log_prob``) and copies them into the target actors, the critics untouched.
* :class:`DemonstrationGradient` keeps the demonstrations in an SB3 learner's loss (PPO, A2C):
  every gradient step of its optimiser also descends ``weight`` × the policy's negative
  log-likelihood of a minibatch of them, DAPG's demonstration-augmented policy gradient
  (Rajeswaran et al. 2018), as MADDPG's and MAAC's ``keep_demonstrations`` do for their actors.
* :func:`warm_start` (:func:`warm_start_run` from a run's configs) does both for an SB3 model, a
  per-role team or one of the package's learners and returns a line for the run's summary (with the seconds it took, which the run's own wall time, counted from its first
  step, leaves out).
"""

from __future__ import annotations

import numpy as np

from pz_faultyrobots.soccer.arena import PLAYERS

#: minibatch size and learning rate of :func:`clone` (Adam)
BATCH_SIZE = 256
LEARNING_RATE = 1e-3


def _role(agent: str) -> str:
    return agent.rsplit("_", 1)[-1]


def collect(env_id: str, env_kwargs: dict, agents, opponents, agent_indicator: bool, games: int, noise: float,
            seed: int) -> dict:
    """Demonstrations of the scripted team; ``{"obs": (N, obs_size), "actions": (N, ...),
    "slot": (N,), "game": (N,), "reward": (N,), "track": (N,), "games": games}`` with ``slot``
    the index in ``agents`` whose policy a row teaches (an opponent's row teaches the slot of its
    role), ``game`` the game it comes from, ``reward`` what its player received for the step and
    ``track`` its player's game (for :func:`discounted_returns`)."""
    import pz_faultyrobots
    from pz_faultyrobots.soccer.scripted import RandomPlayer, scripted_team
    from pz_faultyrobots.wrappers.sb3 import SlotLayout

    if games < 1:
        raise ValueError(f"games must be >= 1, got {games}")
    if not 0.0 <= noise <= 1.0:
        raise ValueError(f"noise must be in [0, 1], got {noise}")
    env = pz_faultyrobots.make(env_id, **env_kwargs)
    agents, opponents = list(agents), list(opponents)
    layout = SlotLayout(env, agents, agent_indicator, opponents)
    if agent_indicator:  # opponent j wears slot j's one-hot: it teaches slot j where that slot has its role
        taught = [j if j < len(agents) and _role(agents[j]) == _role(o) else None for j, o in enumerate(opponents)]
    else:  # an opponent teaches the slot of its role
        slot_of_role = {_role(a): i for i, a in enumerate(agents)}
        taught = [slot_of_role.get(_role(o)) for o in opponents]
    rng = np.random.default_rng(seed)
    obs_rows, actions, slots, game_of, rewards, tracks = [], [], [], [], [], []
    try:
        for game in range(games):
            observations, _ = env.reset(seed=int(rng.integers(2**31)))
            players = scripted_team(env, agents)
            scripted = game % 2 == 0
            if scripted:
                players.update(scripted_team(env, opponents))
            else:
                players.update({o: RandomPlayer(env, o, seed=int(rng.integers(2**31))) for o in opponents})
            noisy = {a: RandomPlayer(env, a, seed=int(rng.integers(2**31))) for a in agents + opponents}
            while env.agents:
                alive = [a in observations for a in agents]
                rows = layout.observations(observations, alive)
                labels = {a: players[a](observations[a]) for a in env.agents}
                taken = []  # this step's players, in row order: their rewards come after the step
                for i, agent in enumerate(agents):
                    if alive[i]:
                        taken.append(agent)
                        obs_rows.append(rows[i])
                        actions.append(np.asarray(labels[agent]))
                        slots.append(i)
                        game_of.append(game)
                if scripted:
                    seen = [o in observations for o in opponents]
                    rows = layout.opponent_observations(observations, seen)
                    for j, opponent in enumerate(opponents):
                        if seen[j] and taught[j] is not None:
                            taken.append(opponent)
                            obs_rows.append(rows[j])
                            actions.append(np.asarray(labels[opponent]))
                            slots.append(taught[j])
                            game_of.append(game)
                executed = {}
                for a in env.agents:
                    executed[a] = noisy[a]() if (a in agents or scripted) and rng.random() < noise else labels[a]
                observations, reward, *_ = env.step(executed)
                for player in taken:
                    rewards.append(float(reward.get(player, 0.0)))
                    tracks.append(game * len(PLAYERS) + PLAYERS.index(player))
    finally:
        env.close()
    return {"obs": np.asarray(obs_rows, dtype=np.float32), "actions": np.asarray(actions), "slot": np.asarray(slots),
            "game": np.asarray(game_of), "reward": np.asarray(rewards), "track": np.asarray(tracks), "games": games}


def discounted_returns(data: dict, gamma: float) -> np.ndarray:
    """Every row's discounted return ``sum_k gamma^k r_{t+k}`` along its player's game (a
    ``track``, whose rows are in time order), to the game's end: a truncated game's value beyond
    it is taken as 0."""
    returns = np.zeros(len(data["reward"]))
    running: dict[int, float] = {}
    for k in range(len(returns) - 1, -1, -1):
        track = int(data["track"][k])
        running[track] = data["reward"][k] + gamma * running.get(track, 0.0)
        returns[k] = running[track]
    return returns


def clone(policy, obs: np.ndarray, actions: np.ndarray, epochs: int, seed: int, returns: np.ndarray | None = None) -> dict:
    """Fit ``policy``'s (an SB3 ``ActorCriticPolicy``) action distribution to the demonstrations
    by maximum likelihood: ``epochs`` passes of Adam over minibatches. With ``returns``
    (:func:`discounted_returns`) the value network is fitted to them on the same minibatches (mean
    squared error, its own Adam), so the critic that starts training knows what the clone's games
    are worth; else it is left as it is. Returns the final mean negative log-likelihood, for
    discrete actions the share of rows whose most likely action is the teacher's, and with
    ``returns`` the value's explained variance."""
    import torch

    if len(obs) == 0:
        raise ValueError("no demonstrations to clone")
    device = policy.device
    x = torch.as_tensor(obs, dtype=torch.float32, device=device)
    y = torch.as_tensor(actions, device=device)
    target = None if returns is None else torch.as_tensor(returns, dtype=torch.float32, device=device)
    value_params = list(policy.value_net.parameters()) + list(policy.mlp_extractor.value_net.parameters())
    ids = {id(p) for p in value_params}
    optimiser = torch.optim.Adam([p for p in policy.parameters() if id(p) not in ids], lr=LEARNING_RATE)
    value_optimiser = torch.optim.Adam(value_params, lr=LEARNING_RATE) if target is not None else None
    generator = torch.Generator().manual_seed(seed)
    n = len(x)
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.randperm(n, generator=generator).to(device)
        for k in range(0, n, BATCH_SIZE):
            batch = order[k:k + BATCH_SIZE]
            values, log_prob, _ = policy.evaluate_actions(x[batch], y[batch])
            loss = -log_prob.mean()
            optimiser.zero_grad()
            if value_optimiser is not None:
                value_optimiser.zero_grad()
                loss = loss + torch.nn.functional.mse_loss(values.flatten(), target[batch])
            loss.backward()
            optimiser.step()
            if value_optimiser is not None:
                value_optimiser.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        values, log_prob, _ = policy.evaluate_actions(x, y)
        result = {"nll": float(-log_prob.mean()), "samples": n}
        if y.dtype in (torch.int64, torch.int32):
            chosen = policy.get_distribution(x).mode()
            result["accuracy"] = float((chosen.reshape(y.shape) == y).reshape(n, -1).all(dim=1).float().mean())
        if target is not None:
            result["explained_variance"] = float(1.0 - (target - values.flatten()).var() / target.var().clamp_min(1e-12))
    return result


def learner_rows(learner, data: dict):
    """``(obs (agents, n, obs_size), actions (agents, n, ...), rows)``: every agent's first ``n``
    demonstrations (``n`` the fewest any agent has) as tensors on the learner's device, and their
    row indices in ``data``."""
    import torch

    if not hasattr(learner, "demo_log_prob"):
        raise ValueError(f"{type(learner).__name__}'s actors cannot be cloned (MADDPG's and MAAC's can)")
    rows = [np.flatnonzero(data["slot"] == i) for i in range(learner.n_agents)]
    n = min(len(r) for r in rows)
    if n == 0:
        raise ValueError("no demonstrations to clone")
    rows = np.stack([r[:n] for r in rows])  # every agent's first n rows
    x = torch.as_tensor(data["obs"][rows], dtype=torch.float32, device=learner.device)  # (agents, n, obs)
    return x, torch.as_tensor(data["actions"][rows], device=learner.device), rows


def clone_learner(learner, data: dict, epochs: int, seed: int) -> list[dict]:
    """Fit the actors of one of the package's learners (MADDPG, MAAC: a ``demo_log_prob(obs,
    actions)`` over all agents at once) to ``data`` (:func:`collect`, every slot one agent) by
    maximum likelihood, then copy them into their targets; per agent, as :func:`clone`."""
    import torch

    x, y, rows = learner_rows(learner, data)
    n = x.shape[1]
    optimiser = torch.optim.Adam(learner.actor.parameters(), lr=LEARNING_RATE)
    generator = torch.Generator().manual_seed(seed)
    learner.actor.train()
    for _ in range(epochs):
        order = torch.randperm(n, generator=generator).to(learner.device)
        for k in range(0, n, BATCH_SIZE):
            batch = order[k:k + BATCH_SIZE]
            loss = -learner.demo_log_prob(x[:, batch], y[:, batch]).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
    learner.actor_target.load_state_dict(learner.actor.state_dict())
    learner.actor.eval()
    with torch.no_grad():
        nll = -learner.demo_log_prob(x, y).mean(dim=1)
    learner.actor.train()
    fits = [{"nll": float(v), "samples": n} for v in nll]
    if y.dtype in (torch.int64, torch.int32):
        chosen = learner.env_actions(learner.act(x.transpose(0, 1).cpu().numpy()))  # (n, agents, ...)
        taught = data["actions"][rows].swapaxes(0, 1)
        for i, fit in enumerate(fits):
            fit["accuracy"] = float((chosen[:, i].reshape(n, -1) == taught[:, i].reshape(n, -1)).all(1).mean())
    return fits


class DemonstrationGradient:
    """An SB3 policy's optimiser (``policy.optimizer``, wrapped in place by :meth:`install`) whose
    every ``zero_grad`` leaves the gradient of ``weight`` × the policy's mean negative
    log-likelihood of one minibatch (:data:`BATCH_SIZE`, drawn with its own seeded generator) of
    the demonstrations: SB3's PPO and A2C call ``zero_grad``, ``loss.backward()``, clip and ``step``
    once per gradient step, so each step descends their loss plus the demonstrations' (DAPG's
    augmented gradient, Rajeswaran et al. 2018; the clipping sees both). Everything else, its
    ``state_dict`` and ``param_groups`` (SB3's learning-rate schedule) included, is the optimiser's."""

    def __init__(self, optimizer, policy, obs: np.ndarray, actions: np.ndarray, weight: float, seed: int):
        import torch

        if len(obs) == 0:
            raise ValueError("no demonstrations to keep")
        if not weight > 0:
            raise ValueError(f"weight must be > 0, got {weight}")
        self.optimizer, self.policy, self.weight = optimizer, policy, float(weight)
        self.obs = torch.as_tensor(obs, dtype=torch.float32, device=policy.device)
        self.actions = torch.as_tensor(actions, device=policy.device)
        self.generator = torch.Generator().manual_seed(seed)

    @classmethod
    def install(cls, policy, obs: np.ndarray, actions: np.ndarray, weight: float, seed: int) -> "DemonstrationGradient":
        """Wrap ``policy.optimizer`` (once: a wrapped one is unwrapped first)."""
        inner = policy.optimizer.optimizer if isinstance(policy.optimizer, cls) else policy.optimizer
        policy.optimizer = cls(inner, policy, obs, actions, weight, seed)
        return policy.optimizer

    def demo_loss(self):
        import torch

        index = torch.randint(len(self.obs), (BATCH_SIZE,), generator=self.generator).to(self.obs.device)
        _, log_prob, _ = self.policy.evaluate_actions(self.obs[index], self.actions[index])
        return -self.weight * log_prob.mean()

    def zero_grad(self, set_to_none: bool = True) -> None:
        self.optimizer.zero_grad(set_to_none=set_to_none)
        self.demo_loss().backward()

    def __getattr__(self, name):  # step, state_dict, load_state_dict, param_groups, ...
        if name == "optimizer":  # not yet set (copying, unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.optimizer, name)

    def __deepcopy__(self, memo):
        """A copy of the policy (a frozen self-play opponent) does not train: the plain optimiser."""
        import copy

        return copy.deepcopy(self.optimizer, memo)


def _line(games: int, noise: float, epochs: int, names, fits, seconds: float, kept: str = "") -> str:
    parts = [f"{name}: {fit['samples']} samples, NLL {fit['nll']:.3f}"
             + (f", teacher's action {fit['accuracy']:.1%}" if "accuracy" in fit else "")
             + (f", value explained variance {fit['explained_variance']:.2f}" if "explained_variance" in fit else "")
             for name, fit in zip(names, fits)]
    return (f"demonstrations: {games} games of the scripted team (noise {noise:g}), cloned for {epochs} epochs; "
            + "; ".join(parts) + kept + f"; took {seconds:.1f} s (before the run's wall time)")


def _again(games: int, weight: float, whose: str, seconds: float) -> str:
    return (f"demonstrations: {games} games of the scripted team collected again for the {whose} loss "
            f"(weight {weight:g}); took {seconds:.1f} s")


def warm_start_run(models, shared: bool, env_cfg, run_cfg, selfplay, layout, clone_actors: bool = True) -> str:
    """:func:`warm_start` as a run does it: its env, seed and ``SelfPlayConfig`` demonstration
    options, its slot ``layout`` (the runner's ``PettingZooVecEnv.layout``). ``clone_actors=False``
    (a resumed off-policy run) only collects the same demonstrations again for the actors' loss."""
    return warm_start(models, shared, env_cfg.env_id, env_cfg.make_kwargs(), layout.agents, layout.opponents,
                      layout.indicator, selfplay.demo_games, selfplay.demo_noise, selfplay.demo_epochs, run_cfg.seed,
                      value=selfplay.demo_value, keep_weight=selfplay.demo_bc_weight, clone_actors=clone_actors)


def warm_start(models, shared: bool, env_id: str, env_kwargs: dict, agents, opponents, agent_indicator: bool,
               games: int, noise: float, epochs: int, seed: int, value: bool = False, keep_weight: float = 0.0,
               clone_actors: bool = True) -> str:
    """Behaviour-clone the scripted team into ``models``: SB3 models (one for every slot with
    ``shared``, else one per slot, in ``agents`` order; with ``value`` their value networks learn
    the demonstrations' returns at the model's ``gamma``; with ``keep_weight`` each keeps its
    demonstrations in its loss, :class:`DemonstrationGradient`), or one of the package's learners
    (``models`` that learner alone, see :func:`clone_learner`), which with ``keep_weight`` also
    keeps the demonstrations for its actors' loss (``keep_demonstrations``). ``clone_actors=False``
    (a resumed run) only keeps them; the summary line."""
    import time

    if not env_id.startswith("soccer"):
        raise ValueError(f"demo_games clones the scripted soccer team; env {env_id!r} has none "
                         "(use soccer_twos-v0 or set demo_games 0)")
    start = time.time()
    data = collect(env_id, env_kwargs, agents, opponents, agent_indicator, games, noise, seed)
    if not isinstance(models, (list, tuple)):
        fits = clone_learner(models, data, epochs, seed) if clone_actors else None
        kept = ""
        if keep_weight:
            x, y, _ = learner_rows(models, data)
            models.keep_demonstrations(x, y, keep_weight)
            kept = f"; kept in the actors' loss (weight {keep_weight:g}, {x.shape[1]} per agent)"
        if fits is None:
            return _again(games, keep_weight, "actors'", time.time() - start)
        return _line(games, noise, epochs, agents, fits, time.time() - start, kept)
    fits, kept = [], []
    for i, model in enumerate(models):
        rows = slice(None) if shared else data["slot"] == i
        if clone_actors:
            returns = discounted_returns(data, model.gamma)[rows] if value else None
            fits.append(clone(model.policy, data["obs"][rows], data["actions"][rows], epochs, seed + i, returns))
        if keep_weight:
            DemonstrationGradient.install(model.policy, data["obs"][rows], data["actions"][rows], keep_weight, seed + i)
            kept.append(len(data["obs"][rows]))
    note = f"; kept in the policies' loss (weight {keep_weight:g}, {'/'.join(map(str, kept))} rows)" if keep_weight else ""
    if not clone_actors:
        return _again(games, keep_weight, "policies'", time.time() - start)
    names = ["shared policy"] if shared else agents
    return _line(games, noise, epochs, names, fits, time.time() - start, note)
