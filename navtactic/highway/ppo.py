"""PPO on the batched simulator: thousands of roads at once, large batches, normalised observations and
advantages (the learner ``ppo-batched``).

SB3's PPO steps a ``VecEnv`` through Python objects one call per step and updates in small minibatches; on
this simulator it trains at about 1,500 steps a second. This one keeps the whole rollout in arrays: each
step is one call of the batched simulator for every road and one forward pass of the policy for all of
them, and the update runs on minibatches of thousands of transitions (``benchmarks/training_speed.py``
puts every learner's steps a second side by side).

The algorithm is PPO with the choices driving work on batched simulators makes: a Gaussian policy with a
learned state-independent log standard deviation (actions clipped to [-1, 1] for the simulator, the
log-probability of the unclipped sample), a separate value network, GAE(λ), advantages normalised per
minibatch, the clipped surrogate, gradient clipping, and observations normalised by running mean and
variance (frozen into the saved policy). An episode cut by the time limit is bootstrapped with the value of
its last observation. The training curve (``curve.json``) has one row an update: the episodes that ended
in its rollout, their mean return (tactical units) and collision rate. Roads start from the run's episode
seeds (road ``i`` from the ``i``-th) and each later episode of a road goes on with its generator, as on the
other learners' batched runs. ``normalize_reward`` divides the learner's rewards by the running standard
deviation of its discounted returns. ``encoder`` reads the observation through ego-attention or deep sets, which
do not depend on the order of the other vehicles' rows, instead of the MLP over the flattened rows
(:mod:`navtactic.highway.encoders`).

A checkpoint (every ``checkpoint_minutes`` after an update, and at the end) holds the networks, the optimiser,
the normaliser, the simulator's whole state and the random streams, so a resumed run, or a longer budget
resumed from a finished one, equals the uninterrupted run.

The run (:func:`_train`) reads top to bottom as CleanRL's single-file PPO does: :func:`_start` (or
:func:`_resume` from a checkpoint), then for each update :func:`_rollout`, :func:`_advantages`, :func:`_update`
and :func:`_record`, a :func:`_checkpoint` now and then, and :func:`_finish`, which saves the policy.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from navtactic.artifacts import atomic_write_json, read_json
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError
from navtactic.highway.encoders import HEADS, Layout, describe, encoder, from_description, shared_statistics
from navtactic.highway.job import (
    CHECKPOINT,
    HighwayTrainJob,
    check_budget,
    check_out_dir,
    decision_rate,
    episode_seed,
    task_defaults,
    write_run,
)
from navtactic.highway.options import PpoBatchedOptions
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import torch_run
from navtactic.seeding import check_seed

if TYPE_CHECKING:
    from navtactic.highway.sim.simulator import BatchedHighway

WEIGHTS = "policy.pt"
STEPS = 20_000_000
"""The default step budget (about 15 minutes here)."""


def training_reward(reward: np.ndarray, action: np.ndarray, scale: float, steer_cost: float) -> np.ndarray:
    """The reward the learner sees for each road: the task's reward times ``scale``, less ``steer_cost`` times the
    magnitude of the action's steering as the simulator applies it (clipped to [-1, 1])."""
    out = reward * scale
    if steer_cost:
        out = out - steer_cost * np.abs(np.clip(action[:, 1], -1.0, 1.0))
    return out


def headway_shortfall(sim: BatchedHighway, forward_speed: np.ndarray, target: float) -> np.ndarray:
    """For each road, the share by which the ego's time headway to the vehicle ahead in its lane falls short of
    ``target`` [s]: 1 - headway / target, clipped to [0, 1]; 0 with no vehicle ahead in range or standing still
    (the headway of navtactic.highway.behaviour.step_measures, on the simulator's state)."""
    from navtactic.highway.behaviour import step_measures
    from navtactic.highway.sim.layout import LANE, LENGTH, X

    x = sim.f[:, :, X]
    _, _, headway = step_measures(
        x, x, sim.k[:, :, LANE], sim.count - len(sim.objects), sim.ego, LENGTH, forward_speed, forward_speed * 0.0
    )
    return np.where(np.isnan(headway), 0.0, np.clip(1.0 - headway / target, 0.0, 1.0))


class RunningNorm:
    """Running mean and variance of observations (Chan's parallel update, as SB3's ``RunningMeanStd``)."""

    def __init__(self, size: int) -> None:
        self.mean = np.zeros(size)
        self.var = np.ones(size)
        self.count = 1e-4

    def update(self, x: np.ndarray) -> None:
        mean, var, n = x.mean(axis=0), x.var(axis=0), x.shape[0]
        delta, total = mean - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + var * n + delta**2 * self.count * n / total) / total
        self.count = total

    def state(self) -> dict:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": self.count}

    def load(self, state: dict) -> None:
        self.mean, self.var, self.count = np.asarray(state["mean"]), np.asarray(state["var"]), float(state["count"])


def mlp(sizes: list[int], out: int, gain: float) -> nn.Sequential:
    """tanh hidden layers, orthogonal initialisation (``gain`` on the output layer), as SB3's PPO."""
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        linear = nn.Linear(a, b)
        nn.init.orthogonal_(linear.weight, np.sqrt(2))
        nn.init.zeros_(linear.bias)
        layers += [linear, nn.Tanh()]
    head = nn.Linear(sizes[-1], out)
    nn.init.orthogonal_(head.weight, gain)
    nn.init.zeros_(head.bias)
    return nn.Sequential(*layers, head)


class ActorCritic(nn.Module):
    """The policy (mean of a Gaussian, log standard deviation per action) and the value network, apart; with an
    ``encoder`` other than ``mlp`` (:mod:`navtactic.highway.encoders`, on observations of ``layout``) each of them
    reads the observation through its own encoder before its hidden layers."""

    obs_mean: torch.Tensor
    obs_std: torch.Tensor

    def __init__(
        self,
        inputs: int,
        actions: int,
        hidden: list[int],
        log_std: float,
        encoder_name: str = "mlp",
        layout: Layout | None = None,
        embed: list[int] | None = None,
        heads: int = HEADS,
    ) -> None:
        super().__init__()
        self.layout = None if encoder_name == "mlp" else layout
        if self.layout is None:
            self.pi = mlp([inputs, *hidden], actions, 0.01)
            self.vf = mlp([inputs, *hidden], 1, 1.0)
        else:
            if self.layout.inputs != inputs:
                raise ValueError(f"a layout of {self.layout.inputs} inputs for {inputs}")
            reads = encoder(encoder_name, self.layout, embed, heads)
            self.pi = nn.Sequential(reads, *mlp([reads.out, *hidden], actions, 0.01))
            reads = encoder(encoder_name, self.layout, embed, heads)
            self.vf = nn.Sequential(reads, *mlp([reads.out, *hidden], 1, 1.0))
        self.log_std = nn.Parameter(torch.full((actions,), float(log_std)))
        self.register_buffer("obs_mean", torch.zeros(inputs))
        self.register_buffer("obs_std", torch.ones(inputs))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp((x - self.obs_mean) / self.obs_std, -10.0, 10.0)

    def freeze(self, norm: RunningNorm) -> None:
        """Take the observation statistics of ``norm`` (the policy normalises with them until the next call); an
        encoder's shared among the other vehicles' rows (:func:`~navtactic.highway.encoders.shared_statistics`)."""
        if self.layout is None:
            mean, std = norm.mean, np.sqrt(norm.var + 1e-8)
        else:
            mean, std = shared_statistics(self.layout, norm.mean, norm.var)
        with torch.no_grad():
            self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
            self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32))


class BatchedPpoPolicy:
    """A trained ``ppo-batched`` policy: the mean action of the Gaussian, clipped to [-1, 1]."""

    kind = "ppo-batched"

    def __init__(self, net: ActorCritic, description: dict) -> None:
        self.net, self.description = net, description

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 2
        x = torch.from_numpy(obs.reshape(1 if single else obs.shape[0], -1))
        with torch.no_grad():
            out = self.net.pi(self.net.normalise(x)).clamp(-1.0, 1.0).numpy()
        return out[0] if single else out

    def save(self, directory: Path) -> None:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        tmp = directory / (WEIGHTS + ".tmp")
        torch.save(self.net.state_dict(), tmp)
        tmp.replace(directory / WEIGHTS)


def load(directory: Path, sidecar: dict) -> BatchedPpoPolicy:
    """Loader of ``ppo-batched``: the networks rebuilt from the sidecar's description and the saved weights."""
    description = sidecar.get("model")
    if not isinstance(description, dict) or "hidden" not in description:
        raise PolicyFileError(f"{directory}'s sidecar does not describe a ppo-batched model.")
    name, layout, embed, heads = from_description(description, directory, "ppo-batched")
    inputs, actions, hidden = int(description["inputs"]), int(description["actions"]), list(description["hidden"])
    net = ActorCritic(inputs, actions, hidden, 0.0, name, layout, embed, heads)
    path = Path(directory) / WEIGHTS
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        net.load_state_dict(state)
    except FileNotFoundError:
        raise PolicyFileError(f"{path} does not exist.") from None
    except (RuntimeError, OSError, EOFError, ValueError, KeyError) as exc:  # a foreign or broken file
        raise PolicyFileError(f"{path} is not the weights its sidecar describes ({type(exc).__name__}).") from None
    net.eval()
    return BatchedPpoPolicy(net, description)


def resolve_options(job: HighwayTrainJob) -> dict:
    """The job's options over the learner's defaults, with the task's γ, reward scale and simulator checked."""
    opts = PpoBatchedOptions.resolve(job.options, job.algo)
    if job.simulator != "batched":
        raise NavtacticError(
            f'{job.algo} trains on the batched simulator only: set simulator = "batched" (--sim batched).'
        )
    task = task_defaults(job.env, job.overrides, decision_rate(job.overrides))
    for name, value in task.items():
        if opts[name] is None:
            opts[name] = value
    if opts["batch_size"] > opts["n_envs"] * opts["n_steps"]:
        raise NavtacticError(
            f"batch_size ({opts['batch_size']}) is more than a rollout holds (n_envs × n_steps = "
            f"{opts['n_envs'] * opts['n_steps']})."
        )
    opts.pop("minutes", None)
    return opts


def train(job: HighwayTrainJob) -> tuple[BatchedPpoPolicy, dict]:
    """Train ``job`` on the batched simulator, save the policy and its sidecar into ``job.out``."""
    check_seed(job.seed, "seed")
    check_budget(job)
    opts = resolve_options(job)
    out = job.folder()
    check_out_dir(out, job.resume, (out / CHECKPOINT / "state.pt").exists())
    with torch_run(job.seed, job.threads):
        return _train(job, opts, out)


def _train(job: HighwayTrainJob, opts: dict, out: Path) -> tuple[BatchedPpoPolicy, dict]:
    """The run: a rollout of every road, its advantages, the update on it, and a checkpoint now and then, until the
    step budget or the clock ends it; then the saved policy."""
    total = int(job.steps or STEPS)
    run = _start(job, opts, out)
    if job.resume:
        _resume(run, total)
    else:
        run.sim.reset([episode_seed(job.seed, i) for i in range(run.n)])
    run.obs = run.sim.observe().reshape(run.n, run.inputs)
    run.start = time.perf_counter()
    deadline = None if job.minutes is None else job.minutes * 60.0 - run.seconds_before
    run.last_checkpoint = time.perf_counter()
    buf = _Rollout.empty(int(opts["n_steps"]), run.n, run.inputs, run.actions)
    gamma, lam = float(opts["gamma"]), float(opts["gae_lambda"])
    with TrainingProgress(job.progress, f"{job.algo} on {job.env}", total, completed=run.done_steps) as bar:
        while run.done_steps < total and (deadline is None or time.perf_counter() - run.start < deadline):
            ended_returns, ended_crashes = _rollout(run, buf)
            advantages, targets = _advantages(buf, gamma, lam)
            run.norm.update(buf.obs.reshape(-1, run.inputs).astype(np.float64))
            _update(run.net, run.optimiser, opts, buf.obs, buf.act, buf.logp, advantages, targets, run.noise)
            bar.advance(_record(run, ended_returns, ended_crashes, buf.transitions), buf.transitions)
            if time.perf_counter() - run.last_checkpoint >= job.checkpoint_minutes * 60 and run.done_steps < total:
                _checkpoint(run)
    return _finish(run, total)


@dataclass
class _Rollout:
    """One rollout: ``horizon`` steps of ``n`` roads (the values one step past its end too)."""

    obs: np.ndarray
    act: np.ndarray
    logp: np.ndarray
    val: np.ndarray
    rew: np.ndarray
    done: np.ndarray

    @classmethod
    def empty(cls, horizon: int, n: int, inputs: int, actions: int) -> _Rollout:
        return cls(
            obs=np.zeros((horizon, n, inputs), dtype=np.float32),
            act=np.zeros((horizon, n, actions), dtype=np.float32),
            logp=np.zeros((horizon, n), dtype=np.float32),
            val=np.zeros((horizon + 1, n), dtype=np.float32),
            rew=np.zeros((horizon, n), dtype=np.float32),
            done=np.zeros((horizon, n), dtype=np.float32),
        )

    @property
    def transitions(self) -> int:
        """Its steps of all roads: the environment steps it trains on."""
        return int(self.rew.size)


@dataclass
class _Run:
    """A run under way: its job, the simulator and the networks, the random streams, what it has recorded and its
    clock; everything a checkpoint holds."""

    job: HighwayTrainJob
    opts: dict
    out: Path
    sim: BatchedHighway
    """The batched simulator's ``n_envs`` roads."""
    net: ActorCritic
    optimiser: torch.optim.Optimizer
    norm: RunningNorm
    """The running statistics of the observations (frozen into the policy at each rollout)."""
    return_norm: RunningNorm
    """The running variance of the discounted return, with ``normalize_reward``."""
    discounted: np.ndarray
    """Each road's discounted return so far, with ``normalize_reward``."""
    noise: torch.Generator
    """The stream of the policy's action noise and of the minibatches' order."""
    returns: np.ndarray
    """The return of each road's episode under way (tactical units)."""
    obs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))
    """Each road's observation, flattened (the next rollout starts from it)."""
    curve: list[dict] = field(default_factory=list)
    lagrange: float = 0.0
    """With ``incident_target``: what an incident costs the learner now (tactical units)."""
    incidents: float = 0.0
    km: float = 0.0
    """With ``incident_target``: the incidents and kilometres of the rollouts so far, each rollout's half of the
    running sums the one before (the multiplier's incident rate)."""
    done_steps: int = 0
    episodes: int = 0
    seconds_before: float = 0.0
    """Training seconds before this process (a resumed run's)."""
    start: float = 0.0
    last_checkpoint: float = 0.0

    @property
    def n(self) -> int:
        return int(self.opts["n_envs"])

    @property
    def inputs(self) -> int:
        return int(np.prod(self.sim.single_observation_space.shape))

    @property
    def actions(self) -> int:
        return int(np.prod(self.sim.single_action_space.shape or (1,)))

    @property
    def checkpoint_dir(self) -> Path:
        return self.out / CHECKPOINT

    def seconds(self) -> float:
        """Its training seconds so far, those before a resume included."""
        return self.seconds_before + time.perf_counter() - self.start


def _start(job: HighwayTrainJob, opts: dict, out: Path) -> _Run:
    """A fresh run: the simulator, the networks (initialised from the run's torch seed), the optimiser and the
    normalisers, the action noise seeded by the run's seed."""
    from navtactic.highway.sim.simulator import BatchedHighway

    n = int(opts["n_envs"])
    sim = BatchedHighway(job.env, n, copy.deepcopy(job.overrides))
    inputs = int(np.prod(sim.single_observation_space.shape))
    actions = int(np.prod(sim.single_action_space.shape or (1,)))
    hidden, layout = list(opts["net_arch"]), Layout.of(sim)
    net = ActorCritic(inputs, actions, hidden, float(opts["log_std_init"]), opts["encoder"], layout)
    optimiser = torch.optim.Adam(net.parameters(), lr=float(opts["learning_rate"]), eps=1e-5)
    norm, return_norm, discounted = RunningNorm(inputs), RunningNorm(1), np.zeros(n)
    noise = torch.Generator().manual_seed(job.seed)
    return _Run(job, opts, out, sim, net, optimiser, norm, return_norm, discounted, noise, returns=np.zeros(n))


def _resume(run: _Run, total: int) -> None:
    """Take up the run where its checkpoint left it: networks, optimiser, normalisers, random streams, the
    simulator's whole state, the curve and the clock; refused if it is another run's or the budget is spent."""
    job, folder = run.job, run.checkpoint_dir
    state = torch.load(folder / "state.pt", map_location="cpu", weights_only=False)
    meta = state["meta"]
    # as training keys compare them: an option added since the checkpoint was written counts at its default
    given, options = PpoBatchedOptions.keyed(meta["options"]), PpoBatchedOptions.keyed(run.opts)
    if (meta["algo"], meta["env"], meta["seed"], given) != (job.algo, job.env, job.seed, options):
        raise CheckpointError(
            f"the checkpoint in {run.out} is of another run ({meta['algo']} on {meta['env']}, seed {meta['seed']})."
        )
    run.net.load_state_dict(state["net"])
    run.optimiser.load_state_dict(state["optimiser"])
    run.norm.load(state["norm"])
    run.return_norm.load(state["return_norm"])
    run.discounted[:] = meta["discounted"]
    run.noise.set_state(state["noise"])
    run.sim.load_state(folder / "simulator.npz")
    run.done_steps, run.seconds_before, run.episodes = meta["steps"], meta["train_seconds"], meta["episodes"]
    run.returns[:] = meta["returns"]
    run.lagrange, run.incidents, run.km = meta.get("lagrange", [0.0, 0.0, 0.0])
    run.curve = read_json(folder / "curve.json", "training curve")
    if run.done_steps >= total:
        raise CheckpointError(f"{run.out} has already trained {run.done_steps} of {total} steps.")


def _checkpoint(run: _Run) -> None:
    """Save what :func:`_resume` takes up; ``state.pt`` last, so that a checkpoint without it is not one."""
    folder = run.checkpoint_dir
    folder.mkdir(parents=True, exist_ok=True)
    run.sim.save_state(folder / "simulator.npz")
    atomic_write_json(folder / "curve.json", run.curve)
    meta = {
        "algo": run.job.algo,
        "env": run.job.env,
        "seed": run.job.seed,
        "options": run.opts,
        "steps": run.done_steps,
        "episodes": run.episodes,
        "returns": run.returns.tolist(),
        "discounted": run.discounted.tolist(),
        "train_seconds": run.seconds(),
        "lagrange": [run.lagrange, run.incidents, run.km],
    }
    state = {
        "meta": meta,
        "net": run.net.state_dict(),
        "optimiser": run.optimiser.state_dict(),
        "norm": run.norm.state(),
        "return_norm": run.return_norm.state(),
        "noise": run.noise.get_state(),
    }
    tmp = folder / "state.pt.tmp"
    torch.save(state, tmp)
    tmp.replace(folder / "state.pt")
    run.last_checkpoint = time.perf_counter()


def _rollout(run: _Run, buf: _Rollout) -> tuple[list[float], int]:
    """Drive every road ``n_steps`` steps with the policy (its observation statistics frozen for the rollout) into
    ``buf``: the learner's rewards (scaled, less the steering cost, normalised with ``normalize_reward``, a cut
    episode bootstrapped from its last observation's value) and the values one step past the end. The returns
    (tactical units) of the episodes that ended in it, and how many of them crashed."""
    opts, sim, net, n, inputs = run.opts, run.sim, run.net, run.n, run.inputs
    gamma, scale = float(opts["gamma"]), float(opts["reward_scale"])
    net.freeze(run.norm)
    log_std = net.log_std.detach()
    std = torch.exp(log_std)
    ended_returns: list[float] = []
    ended_crashes = 0
    rollout_incidents, rollout_km = 0, 0.0
    obs = run.obs
    for t in range(buf.rew.shape[0]):
        x = torch.from_numpy(obs)
        with torch.no_grad():
            z = net.normalise(x)
            mean, value = net.pi(z), net.vf(z)[:, 0]
            sample = mean + std * torch.randn(mean.shape, generator=run.noise)
            logp = (-0.5 * ((sample - mean) / std) ** 2 - log_std).sum(1)
        action = sample.numpy()
        nxt, reward, terminated, truncated, info = sim.step(np.clip(action, -1.0, 1.0))
        nxt = nxt.reshape(n, inputs)
        reward = training_reward(reward, action, scale, float(opts["steer_cost"]))
        if opts["headway_cost"]:  # the roads that ended are already reset: no cost on their last step
            short = headway_shortfall(sim, info["forward_speed"], float(opts["headway_target"]))
            reward = reward - float(opts["headway_cost"]) * short * ~(terminated | truncated)
        if opts["incident_target"] is not None:  # the constrained learner: each incident at the multiplier's price
            incident = info["crashed"] | info["offroad"]
            reward = reward - scale * run.lagrange * incident
            rollout_incidents += int(incident.sum())
            rollout_km += float(info["progress_m"].sum()) / 1000.0
        if opts["normalize_reward"]:
            run.discounted[:] = run.discounted * gamma + reward
            run.return_norm.update(run.discounted[:, None])
            reward = reward / np.sqrt(run.return_norm.var[0] + 1e-8)
            run.discounted[terminated | truncated] = 0.0
        cut = truncated & ~terminated
        if cut.any():  # the time limit: bootstrap from the value of the episode's last observation
            last = torch.from_numpy(info["final_obs"][cut].reshape(-1, inputs))
            with torch.no_grad():
                reward[cut] += gamma * net.vf(net.normalise(last))[:, 0].numpy()
        buf.obs[t], buf.act[t], buf.logp[t], buf.val[t] = obs, action, logp.numpy(), value.numpy()
        buf.rew[t], buf.done[t] = reward, terminated | truncated
        run.returns += info["rewards"].sum(axis=1)
        ended = np.flatnonzero(terminated | truncated)
        ended_returns += run.returns[ended].tolist()
        ended_crashes += int(info["crashed"][ended].sum())
        run.returns[ended] = 0.0
        obs = nxt
    run.obs = obs
    with torch.no_grad():
        buf.val[-1] = net.vf(net.normalise(torch.from_numpy(obs)))[:, 0].numpy()
    if opts["incident_target"] is not None:
        _price_incidents(run, rollout_incidents, rollout_km)
    return ended_returns, ended_crashes


def _incident_rate(run: _Run) -> float:
    """With ``incident_target``: the running incidents per 1,000 km that the multiplier follows."""
    return 1000.0 * run.incidents / max(run.km, 1e-9)


def _price_incidents(run: _Run, incidents: int, km: float) -> None:
    """The constrained learner's multiplier after a rollout with ``incidents`` in ``km``: the running rate (each
    rollout halves the weight of those before) over ``incident_target``, less 1, times ``lagrange_lr`` is added to
    it, and it stays at 0 or more (dual ascent on the incident rate)."""
    run.incidents, run.km = 0.5 * run.incidents + incidents, 0.5 * run.km + km
    step = float(run.opts["lagrange_lr"]) * (_incident_rate(run) / float(run.opts["incident_target"]) - 1.0)
    run.lagrange = max(0.0, run.lagrange + step)


def _advantages(buf: _Rollout, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """GAE(λ) of the rollout, an episode's end cutting the sum: the advantages and the value targets."""
    horizon, n = buf.rew.shape
    advantages = np.zeros((horizon, n), dtype=np.float32)
    gae = np.zeros(n, dtype=np.float32)
    for t in reversed(range(horizon)):
        keep = 1.0 - buf.done[t]
        delta = buf.rew[t] + gamma * buf.val[t + 1] * keep - buf.val[t]
        gae = delta + gamma * lam * keep * gae
        advantages[t] = gae
    return advantages, advantages + buf.val[:horizon]


def _record(run: _Run, ended_returns: list[float], ended_crashes: int, steps: int) -> str:
    """Count the update's ``steps`` and its episodes; one curve row an update (a 30-minute run ends some 500,000
    episodes): the episodes that ended in its rollout, their mean return and collision rate. The progress line."""
    run.done_steps += steps
    run.episodes += len(ended_returns)
    if ended_returns:
        row = {
            "steps": run.done_steps,
            "episodes": len(ended_returns),
            "return": round(float(np.mean(ended_returns)), 5),
            "collision_rate": round(ended_crashes / len(ended_returns), 5),
        }
        if run.opts["incident_target"] is not None:
            row["incident_price"] = round(run.lagrange, 5)
            row["incidents_per_1000_km"] = round(_incident_rate(run), 5)
        run.curve.append(row)
    last = run.curve[-1] if run.curve else None
    return f"return {last['return']:.2f}, collisions {last['collision_rate']:.1%}" if last else ""


def _finish(run: _Run, total: int) -> tuple[BatchedPpoPolicy, dict]:
    """Save the policy (the observation statistics frozen into it), its curve and sidecar, and a checkpoint a
    longer budget goes on from (``--resume``, as the SB3 learners' runs do); the policy loaded back, the summary."""
    job, sim, out = run.job, run.sim, run.out
    train_seconds = run.seconds()
    run.net.freeze(run.norm)
    description = {
        "observation_space": {"type": "Box", "shape": list(sim.single_observation_space.shape)},
        "action_space": {"type": "Box", "shape": list(sim.single_action_space.shape or ())},
        "inputs": run.inputs,
        "actions": run.actions,
        "hidden": list(run.opts["net_arch"]),
        "encoder": run.opts["encoder"],
    }
    if run.net.layout is not None:
        description["encoder_layout"] = describe(run.net.layout)
    BatchedPpoPolicy(run.net, description).save(out)
    atomic_write_json(out / "curve.json", run.curve)
    summary = write_run(
        job, run.opts, description, copy.deepcopy(job.overrides), run.done_steps, train_seconds, run.episodes, total
    )
    _checkpoint(run)
    return load(out, read_json(out / "policy.json", "model sidecar")), summary


def _update(
    net: ActorCritic,
    optimiser: torch.optim.Optimizer,
    opts: dict,
    obs: np.ndarray,
    act: np.ndarray,
    logp: np.ndarray,
    advantages: np.ndarray,
    targets: np.ndarray,
    generator: torch.Generator,
) -> None:
    """``n_epochs`` passes of the clipped surrogate over the rollout in shuffled minibatches."""
    size = obs.shape[0] * obs.shape[1]
    o = net.normalise(torch.from_numpy(obs.reshape(size, -1)))
    a = torch.from_numpy(act.reshape(size, -1))
    old = torch.from_numpy(logp.reshape(size))
    adv = torch.from_numpy(advantages.reshape(size))
    ret = torch.from_numpy(targets.reshape(size))
    batch, clip = int(opts["batch_size"]), float(opts["clip_range"])
    for _ in range(int(opts["n_epochs"])):
        order = torch.randperm(size, generator=generator)
        for begin in range(0, size - batch + 1, batch):
            idx = order[begin : begin + batch]
            mean = net.pi(o[idx])
            log_std = net.log_std
            new = (-0.5 * ((a[idx] - mean) / torch.exp(log_std)) ** 2 - log_std).sum(1)
            ratio = torch.exp(new - old[idx])
            advantage = adv[idx]
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
            surrogate = -torch.min(ratio * advantage, torch.clamp(ratio, 1 - clip, 1 + clip) * advantage).mean()
            value = net.vf(o[idx])[:, 0]
            value_loss = ((value - ret[idx]) ** 2).mean()
            entropy = log_std.sum()
            loss = surrogate + float(opts["vf_coef"]) * value_loss - float(opts["ent_coef"]) * entropy
            optimiser.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), float(opts["max_grad_norm"]))
            optimiser.step()


__all__: list[Any] = ["BatchedPpoPolicy", "load", "resolve_options", "train"]
