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
deviation of its discounted returns.

A checkpoint (every ``checkpoint_minutes`` after an update, and at the end) holds the networks, the optimiser,
the normaliser, the simulator's whole state and the random streams, so a resumed run, or a longer budget
resumed from a finished one, equals the uninterrupted run.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from navtactic.artifacts import atomic_write_json, read_json
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError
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
    """The policy (mean of a Gaussian, log standard deviation per action) and the value network, apart."""

    obs_mean: torch.Tensor
    obs_std: torch.Tensor

    def __init__(self, inputs: int, actions: int, hidden: list[int], log_std: float) -> None:
        super().__init__()
        self.pi = mlp([inputs, *hidden], actions, 0.01)
        self.vf = mlp([inputs, *hidden], 1, 1.0)
        self.log_std = nn.Parameter(torch.full((actions,), float(log_std)))
        self.register_buffer("obs_mean", torch.zeros(inputs))
        self.register_buffer("obs_std", torch.ones(inputs))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp((x - self.obs_mean) / self.obs_std, -10.0, 10.0)

    def freeze(self, norm: RunningNorm) -> None:
        """Take the observation statistics of ``norm`` (the policy normalises with them until the next call)."""
        with torch.no_grad():
            self.obs_mean.copy_(torch.as_tensor(norm.mean, dtype=torch.float32))
            self.obs_std.copy_(torch.as_tensor(np.sqrt(norm.var + 1e-8), dtype=torch.float32))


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
    net = ActorCritic(int(description["inputs"]), int(description["actions"]), list(description["hidden"]), 0.0)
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
    from navtactic.highway.sim.simulator import BatchedHighway

    total = int(job.steps or STEPS)
    n, horizon = int(opts["n_envs"]), int(opts["n_steps"])
    sim = BatchedHighway(job.env, n, copy.deepcopy(job.overrides))
    inputs = int(np.prod(sim.single_observation_space.shape))
    actions = int(np.prod(sim.single_action_space.shape or (1,)))
    hidden = list(opts["net_arch"])
    net = ActorCritic(inputs, actions, hidden, float(opts["log_std_init"]))
    optimiser = torch.optim.Adam(net.parameters(), lr=float(opts["learning_rate"]), eps=1e-5)
    norm = RunningNorm(inputs)
    return_norm = RunningNorm(1)
    """The running variance of the discounted return, with ``normalize_reward``."""
    discounted = np.zeros(n)
    noise = torch.Generator().manual_seed(job.seed)
    gamma, lam, scale = float(opts["gamma"]), float(opts["gae_lambda"]), float(opts["reward_scale"])
    done_steps, seconds_before, episodes = 0, 0.0, 0
    curve: list[dict] = []
    returns = np.zeros(n)
    checkpoint_dir = out / CHECKPOINT
    if job.resume:
        state = torch.load(checkpoint_dir / "state.pt", map_location="cpu", weights_only=False)
        meta = state["meta"]
        if (meta["algo"], meta["env"], meta["seed"], meta["options"]) != (job.algo, job.env, job.seed, opts):
            raise CheckpointError(
                f"the checkpoint in {out} is of another run ({meta['algo']} on {meta['env']}, seed {meta['seed']})."
            )
        net.load_state_dict(state["net"])
        optimiser.load_state_dict(state["optimiser"])
        norm.load(state["norm"])
        return_norm.load(state["return_norm"])
        discounted[:] = meta["discounted"]
        noise.set_state(state["noise"])
        sim.load_state(checkpoint_dir / "simulator.npz")
        done_steps, seconds_before, episodes = meta["steps"], meta["train_seconds"], meta["episodes"]
        returns[:] = meta["returns"]
        curve = read_json(checkpoint_dir / "curve.json", "training curve")
        if done_steps >= total:
            raise CheckpointError(f"{out} has already trained {done_steps} of {total} steps.")
    else:
        sim.reset([episode_seed(job.seed, i) for i in range(n)])
    obs = sim.observe().reshape(n, inputs)
    start = time.perf_counter()
    deadline = None if job.minutes is None else job.minutes * 60.0 - seconds_before
    last_checkpoint = time.perf_counter()

    def checkpoint() -> None:
        checkpoint_dir.mkdir(parents=True, exist_ok=True)
        sim.save_state(checkpoint_dir / "simulator.npz")
        atomic_write_json(checkpoint_dir / "curve.json", curve)
        meta = {
            "algo": job.algo,
            "env": job.env,
            "seed": job.seed,
            "options": opts,
            "steps": done_steps,
            "episodes": episodes,
            "returns": returns.tolist(),
            "discounted": discounted.tolist(),
            "train_seconds": seconds_before + time.perf_counter() - start,
        }
        state = {
            "meta": meta,
            "net": net.state_dict(),
            "optimiser": optimiser.state_dict(),
            "norm": norm.state(),
            "return_norm": return_norm.state(),
            "noise": noise.get_state(),
        }
        tmp = checkpoint_dir / "state.pt.tmp"
        torch.save(state, tmp)
        tmp.replace(checkpoint_dir / "state.pt")  # last: a checkpoint without it is not one

    buf_obs = np.zeros((horizon, n, inputs), dtype=np.float32)
    buf_act = np.zeros((horizon, n, actions), dtype=np.float32)
    buf_logp = np.zeros((horizon, n), dtype=np.float32)
    buf_val = np.zeros((horizon + 1, n), dtype=np.float32)
    buf_rew = np.zeros((horizon, n), dtype=np.float32)
    buf_done = np.zeros((horizon, n), dtype=np.float32)
    with TrainingProgress(job.progress, f"{job.algo} on {job.env}", total, completed=done_steps) as bar:
        while done_steps < total and (deadline is None or time.perf_counter() - start < deadline):
            net.freeze(norm)
            log_std = net.log_std.detach()
            std = torch.exp(log_std)
            ended_returns: list[float] = []
            ended_crashes = 0
            for t in range(horizon):
                x = torch.from_numpy(obs)
                with torch.no_grad():
                    z = net.normalise(x)
                    mean, value = net.pi(z), net.vf(z)[:, 0]
                    sample = mean + std * torch.randn(mean.shape, generator=noise)
                    logp = (-0.5 * ((sample - mean) / std) ** 2 - log_std).sum(1)
                action = sample.numpy()
                nxt, reward, terminated, truncated, info = sim.step(np.clip(action, -1.0, 1.0))
                nxt = nxt.reshape(n, inputs)
                reward = training_reward(reward, action, scale, float(opts["steer_cost"]))
                if opts["normalize_reward"]:
                    discounted[:] = discounted * gamma + reward
                    return_norm.update(discounted[:, None])
                    reward = reward / np.sqrt(return_norm.var[0] + 1e-8)
                    discounted[terminated | truncated] = 0.0
                cut = truncated & ~terminated
                if cut.any():  # the time limit: bootstrap from the value of the episode's last observation
                    last = torch.from_numpy(info["final_obs"][cut].reshape(-1, inputs))
                    with torch.no_grad():
                        reward[cut] += gamma * net.vf(net.normalise(last))[:, 0].numpy()
                buf_obs[t], buf_act[t], buf_logp[t], buf_val[t] = obs, action, logp.numpy(), value.numpy()
                buf_rew[t], buf_done[t] = reward, terminated | truncated
                returns += info["rewards"].sum(axis=1)
                ended = np.flatnonzero(terminated | truncated)
                ended_returns += returns[ended].tolist()
                ended_crashes += int(info["crashed"][ended].sum())
                returns[ended] = 0.0
                obs = nxt
            with torch.no_grad():
                buf_val[horizon] = net.vf(net.normalise(torch.from_numpy(obs)))[:, 0].numpy()
            advantages = np.zeros((horizon, n), dtype=np.float32)
            gae = np.zeros(n, dtype=np.float32)
            for t in reversed(range(horizon)):
                keep = 1.0 - buf_done[t]
                delta = buf_rew[t] + gamma * buf_val[t + 1] * keep - buf_val[t]
                gae = delta + gamma * lam * keep * gae
                advantages[t] = gae
            targets = advantages + buf_val[:horizon]
            norm.update(buf_obs.reshape(-1, inputs).astype(np.float64))
            _update(net, optimiser, opts, buf_obs, buf_act, buf_logp, advantages, targets, noise)
            done_steps += horizon * n
            episodes += len(ended_returns)
            if ended_returns:  # one row an update: a 30-minute run ends some 500,000 episodes
                curve.append(
                    {
                        "steps": done_steps,
                        "episodes": len(ended_returns),
                        "return": round(float(np.mean(ended_returns)), 5),
                        "collision_rate": round(ended_crashes / len(ended_returns), 5),
                    }
                )
            status = f"return {curve[-1]['return']:.2f}, collisions {curve[-1]['collision_rate']:.1%}" if curve else ""
            bar.advance(status, horizon * n)
            if time.perf_counter() - last_checkpoint >= job.checkpoint_minutes * 60 and done_steps < total:
                checkpoint()
                last_checkpoint = time.perf_counter()
    train_seconds = seconds_before + time.perf_counter() - start
    net.freeze(norm)
    description = {
        "observation_space": {"type": "Box", "shape": list(sim.single_observation_space.shape)},
        "action_space": {"type": "Box", "shape": list(sim.single_action_space.shape or ())},
        "inputs": inputs,
        "actions": actions,
        "hidden": hidden,
    }
    policy = BatchedPpoPolicy(net, description)
    policy.save(out)
    atomic_write_json(out / "curve.json", curve)
    summary = write_run(
        job, opts, description, copy.deepcopy(job.overrides), done_steps, train_seconds, episodes, total
    )
    checkpoint()  # a longer budget goes on from here (--resume), as the SB3 learners' runs do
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
