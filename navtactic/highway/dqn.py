"""The thesis's MLP-DQN on the batched simulator: hundreds of roads at once, a replay buffer of arrays (the
learner ``dqn-batched``).

SB3's DQN steps a ``VecEnv`` through Python objects and trains at about 360 steps a second here, so the MLP-DQN of
the tactical comparison trained on 1/70th of PPO's samples. This one keeps everything in arrays, as ``ppo-batched``
does: each step is one call of the batched simulator for every road and one forward pass of the Q-network for all
of them, the transitions go into a replay buffer of arrays, and each step trains ``gradient_steps`` minibatches of
``batch_size`` (``benchmarks/training_speed.py`` puts its steps a second beside every other learner's).

The algorithm is the thesis's deep Q-learning (its Algorithm 1 on the grid task: an MLP of the observation giving a
value per action, ε-greedy exploration, a replay memory, a target network) on highway-env's ``DiscreteAction``: the
continuous acceleration x steering space quantized to ``actions_per_axis`` values per axis (5 x 5 = 25 actions, as
the SB3 ``dqn``). As DQN is run today (Mnih et al. 2015, SB3's ``DQN``): ReLU hidden layers, the Huber loss,
gradients clipped to ``max_grad_norm``, the target network copied every ``target_update_interval`` environment
steps, ε falling linearly from 1 to ``exploration_final_eps`` over the first ``exploration_steps``. Options:
``double`` (van Hasselt et al. 2016: the online network picks the next action, the target network values it),
``n_steps`` (the target sums ``n_steps`` discounted rewards before it bootstraps; shorter at an episode's end) and
``encoder`` (ego-attention or deep sets over the vehicles' rows instead of the MLP over the flattened observation:
:mod:`navtactic.highway.encoders`). An episode cut by the time limit bootstraps from its last observation; one
that ended (a crash, off the road, the route's end) does not.

A checkpoint (every ``checkpoint_minutes``, and at the end) holds the networks, the optimiser, the replay buffer,
the transitions under way of the n-step windows, the simulator's whole state and the random streams, so a resumed
run, or a longer budget resumed from a finished one, equals the uninterrupted run.

The run (:func:`_train`) reads as CleanRL's ``dqn.py``: :func:`_start` (or :func:`_resume`), then each step
:func:`_act`, the simulator's step, :func:`_store`, :func:`_learn` and the target's copy, :func:`_record` now and
then, a :func:`_checkpoint`, and :func:`_finish`, which saves the policy.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from navtactic.artifacts import atomic_write_json, read_json
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError
from navtactic.highway.encoders import HEADS, Layout, describe, encoder, from_description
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
from navtactic.highway.options import DqnBatchedOptions
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import torch_run
from navtactic.seeding import check_seed

if TYPE_CHECKING:
    from navtactic.highway.sim.simulator import BatchedHighway

WEIGHTS = "policy.pt"
STEPS = 20_000_000
"""The default step budget."""
CURVE_EVERY = 64
"""Steps of every road between two rows of the training curve."""


def discrete_actions(space: gym.Space) -> int:
    """The number of actions of a ``Discrete`` space (highway-env's quantized ``DiscreteAction``)."""
    if not isinstance(space, gym.spaces.Discrete):
        raise NavtacticError(f"dqn-batched acts in a Discrete action space, not {space}.")
    return int(space.n)


def q_network(
    inputs: int,
    hidden: list[int],
    actions: int,
    encoder_name: str = "mlp",
    layout: Layout | None = None,
    embed: list[int] | None = None,
    heads: int = HEADS,
) -> nn.Sequential:
    """The MLP: ReLU hidden layers, one value per action (PyTorch's default initialisation, as SB3's DQN); with an
    ``encoder`` other than ``mlp`` (:mod:`navtactic.highway.encoders`, on observations of ``layout``) the hidden
    layers read the observation through it."""
    layers: list[nn.Module] = []
    if encoder_name != "mlp":
        if layout is None or layout.inputs != inputs:
            raise ValueError(f"the {encoder_name} encoder needs the layout of the {inputs} inputs")
        reads = encoder(encoder_name, layout, embed, heads)
        layers.append(reads)
        inputs = reads.out
    sizes = [inputs, *hidden]
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(sizes[-1], actions))


class BatchedDqnPolicy:
    """A trained ``dqn-batched`` policy: the action of the highest value, for one observation or a batch."""

    kind = "dqn-batched"

    def __init__(self, net: nn.Sequential, description: dict) -> None:
        self.net, self.description = net, description

    def act(self, obs: np.ndarray) -> np.ndarray | np.integer:
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 2
        x = torch.from_numpy(obs.reshape(1 if single else obs.shape[0], -1))
        with torch.no_grad():
            out = self.net(x).argmax(dim=1).numpy()
        return out[0] if single else out

    def save(self, directory: Path) -> None:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        tmp = directory / (WEIGHTS + ".tmp")
        torch.save(self.net.state_dict(), tmp)
        tmp.replace(directory / WEIGHTS)


def load(directory: Path, sidecar: dict) -> BatchedDqnPolicy:
    """Loader of ``dqn-batched``: the Q-network rebuilt from the sidecar's description and the saved weights."""
    description = sidecar.get("model")
    if not isinstance(description, dict) or "hidden" not in description or "n" not in description:
        raise PolicyFileError(f"{directory}'s sidecar does not describe a dqn-batched model.")
    name, layout, embed, heads = from_description(description, directory, "dqn-batched")
    inputs, hidden, actions = int(description["inputs"]), list(description["hidden"]), int(description["n"])
    net = q_network(inputs, hidden, actions, name, layout, embed, heads)
    path = Path(directory) / WEIGHTS
    try:
        net.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
    except FileNotFoundError:
        raise PolicyFileError(f"{path} does not exist.") from None
    except (RuntimeError, OSError, EOFError, ValueError, KeyError) as exc:  # a foreign or broken file
        raise PolicyFileError(f"{path} is not the weights its sidecar describes ({type(exc).__name__}).") from None
    net.eval()
    return BatchedDqnPolicy(net, description)


def resolve(job: HighwayTrainJob) -> tuple[dict, dict]:
    """The job's options over the learner's defaults (the task's γ and reward scale filled in) and the overrides it
    trains on (highway-env's ``DiscreteAction`` with the options' ``actions_per_axis``); the simulator checked."""
    opts = DqnBatchedOptions.resolve(job.options, job.algo)
    if job.simulator != "batched":
        raise NavtacticError(
            f'{job.algo} trains on the batched simulator only: set simulator = "batched" (--sim batched).'
        )
    overrides = copy.deepcopy(job.overrides)
    overrides["action"] = {
        **overrides.get("action", {}),
        "type": "DiscreteAction",
        "actions_per_axis": int(opts["actions_per_axis"]),
    }
    task = task_defaults(job.env, overrides, decision_rate(overrides))
    for name, value in task.items():
        if opts[name] is None:
            opts[name] = value
    if opts["batch_size"] > opts["buffer_size"]:
        raise NavtacticError(
            f"batch_size ({opts['batch_size']}) is more than the buffer holds ({opts['buffer_size']})."
        )
    opts.pop("minutes", None)
    return opts, overrides


def train(job: HighwayTrainJob) -> tuple[BatchedDqnPolicy, dict]:
    """Train ``job`` on the batched simulator, save the policy and its sidecar into ``job.out``."""
    check_seed(job.seed, "seed")
    check_budget(job)
    opts, overrides = resolve(job)
    out = job.folder()
    check_out_dir(out, job.resume, (out / CHECKPOINT / "state.pt").exists())
    with torch_run(job.seed, job.threads):
        return _train(job, opts, overrides, out)


@dataclass
class _Replay:
    """The replay buffer, a ring of arrays: each transition's observation, action, n-step return, the observation it
    bootstraps from, whether its episode ended there (no bootstrap) and the discount of the bootstrap."""

    obs: np.ndarray
    act: np.ndarray
    ret: np.ndarray
    nxt: np.ndarray
    ended: np.ndarray
    discount: np.ndarray
    size: int = 0
    position: int = 0

    @classmethod
    def empty(cls, capacity: int, inputs: int) -> _Replay:
        return cls(
            obs=np.zeros((capacity, inputs), dtype=np.float32),
            act=np.zeros(capacity, dtype=np.int64),
            ret=np.zeros(capacity, dtype=np.float32),
            nxt=np.zeros((capacity, inputs), dtype=np.float32),
            ended=np.zeros(capacity, dtype=np.float32),
            discount=np.zeros(capacity, dtype=np.float32),
        )

    def add(self, obs, act, ret, nxt, ended, discount) -> None:
        """Append transitions (arrays of one length), the oldest overwritten once the ring is full."""
        capacity = len(self.act)
        for start in range(0, len(act), capacity):  # more at once than the ring holds: the last of them stay
            chunk = slice(start, start + capacity)
            n = len(act[chunk])
            where = (self.position + np.arange(n)) % capacity
            self.obs[where], self.act[where], self.ret[where] = obs[chunk], act[chunk], ret[chunk]
            self.nxt[where], self.ended[where], self.discount[where] = nxt[chunk], ended[chunk], discount[chunk]
            self.position = int((self.position + n) % capacity)
            self.size = min(self.size + n, capacity)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("obs", "act", "ret", "nxt", "ended", "discount")}


@dataclass
class _Windows:
    """The last ``n_steps`` steps of each road, the newest last: what becomes a transition once its n-step return is
    whole (or its episode ends)."""

    obs: np.ndarray
    act: np.ndarray
    rew: np.ndarray
    length: np.ndarray

    @classmethod
    def empty(cls, steps: int, n: int, inputs: int) -> _Windows:
        return cls(
            obs=np.zeros((steps, n, inputs), dtype=np.float32),
            act=np.zeros((steps, n), dtype=np.int64),
            rew=np.zeros((steps, n), dtype=np.float32),
            length=np.zeros(n, dtype=np.int64),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return {"w_obs": self.obs, "w_act": self.act, "w_rew": self.rew, "w_length": self.length}


@dataclass
class _Run:
    """A run under way: its job, the simulator and the networks, the buffer, the random streams, what it has recorded
    and its clock; everything a checkpoint holds."""

    job: HighwayTrainJob
    opts: dict
    overrides: dict
    out: Path
    sim: BatchedHighway
    net: nn.Sequential
    target: nn.Sequential
    optimiser: torch.optim.Optimizer
    replay: _Replay
    windows: _Windows
    explore: np.random.Generator
    """The stream of ε-greedy's coin and random actions."""
    sample: torch.Generator
    """The stream of the minibatches' indices."""
    returns: np.ndarray
    """The return of each road's episode under way (tactical units)."""
    obs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))
    curve: list[dict] = field(default_factory=list)
    done_steps: int = 0
    episodes: int = 0
    updates: int = 0
    seconds_before: float = 0.0
    start: float = 0.0
    last_checkpoint: float = 0.0
    ended_returns: list[float] = field(default_factory=list)
    ended_crashes: int = 0

    @property
    def n(self) -> int:
        return int(self.opts["n_envs"])

    @property
    def inputs(self) -> int:
        return int(np.prod(self.sim.single_observation_space.shape))

    @property
    def actions(self) -> int:
        return discrete_actions(self.sim.single_action_space)

    @property
    def checkpoint_dir(self) -> Path:
        return self.out / CHECKPOINT

    def seconds(self) -> float:
        return self.seconds_before + time.perf_counter() - self.start


def _train(job: HighwayTrainJob, opts: dict, overrides: dict, out: Path) -> tuple[BatchedDqnPolicy, dict]:
    """The run (the thesis's Algorithm 1 on every road at once): each step an ε-greedy action of every road, the
    simulator's step, the transitions into the buffer, ``gradient_steps`` minibatches once ``learning_starts`` steps
    are stored, the target network's copy; until the step budget or the clock ends it; then the saved policy."""
    total = int(job.steps or STEPS)
    run = _start(job, opts, overrides, out)
    if job.resume:
        _resume(run, total)
    else:
        run.sim.reset([episode_seed(job.seed, i) for i in range(run.n)])
        run.obs = run.sim.observe().reshape(run.n, run.inputs)
    run.start = run.last_checkpoint = time.perf_counter()
    deadline = None if job.minutes is None else job.minutes * 60.0 - run.seconds_before
    scale, gamma = float(opts["reward_scale"]), float(opts["gamma"])
    every = int(opts["target_update_interval"])
    with TrainingProgress(job.progress, f"{job.algo} on {job.env}", total, completed=run.done_steps) as bar:
        while run.done_steps < total and (deadline is None or time.perf_counter() - run.start < deadline):
            actions = _act(run, _epsilon(opts, run.done_steps))  # step 1: ε-greedy, every road
            nxt, reward, terminated, truncated, info = run.sim.step(actions)  # step 2: act on the roads
            nxt = nxt.reshape(run.n, run.inputs)
            _store(run, actions, reward * scale, nxt, terminated, truncated, info, gamma)  # step 3: the memory
            before = run.done_steps
            run.done_steps += run.n
            if run.done_steps >= int(opts["learning_starts"]):
                for _ in range(int(opts["gradient_steps"])):
                    _learn(run, gamma)  # step 4: a minibatch of the memory against the target network
            if run.done_steps // every > before // every:  # step 5: the target network takes the online weights
                run.target.load_state_dict(run.net.state_dict())
            run.obs = nxt
            if (run.done_steps // run.n) % CURVE_EVERY == 0:
                bar.advance(_record(run), CURVE_EVERY * run.n)
            if time.perf_counter() - run.last_checkpoint >= job.checkpoint_minutes * 60 and run.done_steps < total:
                _checkpoint(run)
    return _finish(run, total)


def _epsilon(opts: dict, steps: int) -> float:
    """ε after ``steps``: from 1 down to ``exploration_final_eps`` over the first ``exploration_steps``, then
    constant (SB3's linear schedule, over a count of steps rather than a share of the budget)."""
    end, span = float(opts["exploration_final_eps"]), int(opts["exploration_steps"])
    if span <= 0:
        return end
    return float(max(end, 1.0 + (end - 1.0) * min(steps / span, 1.0)))


def _start(job: HighwayTrainJob, opts: dict, overrides: dict, out: Path) -> _Run:
    """A fresh run: the simulator, the Q-network and its target (initialised from the run's torch seed), the
    optimiser, an empty buffer, the exploration and sampling streams seeded by the run's seed."""
    from navtactic.highway.sim.simulator import BatchedHighway

    n = int(opts["n_envs"])
    sim = BatchedHighway(job.env, n, copy.deepcopy(overrides))
    inputs = int(np.prod(sim.single_observation_space.shape))
    actions = discrete_actions(sim.single_action_space)
    net = q_network(inputs, list(opts["net_arch"]), actions, opts["encoder"], Layout.of(sim))
    target = copy.deepcopy(net)
    optimiser = torch.optim.Adam(net.parameters(), lr=float(opts["learning_rate"]))
    replay = _Replay.empty(int(opts["buffer_size"]), inputs)
    windows = _Windows.empty(int(opts["n_steps"]), n, inputs)
    explore = np.random.default_rng([job.seed, 1])
    sample = torch.Generator().manual_seed(job.seed)
    return _Run(job, opts, overrides, out, sim, net, target, optimiser, replay, windows, explore, sample, np.zeros(n))


def _act(run: _Run, epsilon: float) -> np.ndarray:
    """Each road's action: the highest value of the Q-network, or with probability ``epsilon`` one at random."""
    with torch.no_grad():
        greedy = run.net(torch.from_numpy(run.obs)).argmax(dim=1).numpy()
    coin = run.explore.random(run.n) < epsilon
    random = run.explore.integers(run.actions, size=run.n)
    return np.where(coin, random, greedy).astype(np.int64)


def _store(run: _Run, actions, reward, nxt, terminated, truncated, info, gamma: float) -> None:
    """The step into each road's n-step window; the transitions it completes into the buffer: a window's oldest step
    once the window is full, and every step of a window whose episode ended (it bootstraps from the episode's last
    observation unless the episode ended in itself rather than at the time limit). The episodes' returns counted."""
    w, steps = run.windows, run.windows.rew.shape[0]
    w.obs, w.act, w.rew = np.roll(w.obs, -1, axis=0), np.roll(w.act, -1, axis=0), np.roll(w.rew, -1, axis=0)
    w.obs[-1], w.act[-1], w.rew[-1] = run.obs, actions, reward
    w.length = np.minimum(w.length + 1, steps)
    done = terminated | truncated
    powers = gamma ** np.arange(steps, dtype=np.float64)
    full = np.flatnonzero((w.length == steps) & ~done)  # the oldest step's n-step return is whole
    if len(full):
        ret = (powers[:, None] * w.rew[:, full]).sum(axis=0)
        going_on = np.zeros(len(full), dtype=np.float32)
        run.replay.add(w.obs[0, full], w.act[0, full], ret, nxt[full], going_on, np.full(len(full), gamma**steps))
    ended = np.flatnonzero(done)
    if len(ended):
        last = np.stack([np.asarray(info["final_obs"][b], dtype=np.float32).reshape(run.inputs) for b in ended])
        stop = terminated[ended].astype(np.float32)
        for j in range(steps):  # the window's steps from slot j to its newest
            has = np.flatnonzero(w.length[ended] >= steps - j)
            if not len(has):
                continue
            roads = ended[has]
            ret = (powers[: steps - j, None] * w.rew[j:, roads]).sum(axis=0)
            run.replay.add(
                w.obs[j, roads], w.act[j, roads], ret, last[has], stop[has], np.full(len(has), gamma ** (steps - j))
            )
        w.length[ended] = 0
    run.returns += info["rewards"].sum(axis=1)
    run.ended_returns += run.returns[ended].tolist()
    run.ended_crashes += int(info["crashed"][ended].sum())
    run.returns[ended] = 0.0
    run.episodes += len(ended)


def _learn(run: _Run, gamma: float) -> None:
    """One minibatch of the buffer: the Huber loss of each value against its target (the n-step return plus the
    discounted value of the next observation by the target network, of its own best action or, ``double``, of the
    online network's), a clipped gradient step."""
    replay = run.replay
    idx = torch.randint(replay.size, (int(run.opts["batch_size"]),), generator=run.sample).numpy()
    obs, nxt = torch.from_numpy(replay.obs[idx]), torch.from_numpy(replay.nxt[idx])
    act = torch.from_numpy(replay.act[idx])
    with torch.no_grad():
        values = run.target(nxt)
        if run.opts["double"]:
            best = values.gather(1, run.net(nxt).argmax(dim=1, keepdim=True))[:, 0]
        else:
            best = values.max(dim=1).values
        keep = 1.0 - torch.from_numpy(replay.ended[idx])
        target = torch.from_numpy(replay.ret[idx]) + torch.from_numpy(replay.discount[idx]) * keep * best
    q = run.net(obs).gather(1, act[:, None])[:, 0]
    loss = nn.functional.smooth_l1_loss(q, target)
    run.optimiser.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(run.net.parameters(), float(run.opts["max_grad_norm"]))
    run.optimiser.step()
    run.updates += 1


def _record(run: _Run) -> str:
    """A curve row of the episodes that ended since the last (their mean return, tactical units, and collision rate);
    the progress line."""
    if run.ended_returns:
        run.curve.append(
            {
                "steps": run.done_steps,
                "episodes": len(run.ended_returns),
                "return": round(float(np.mean(run.ended_returns)), 5),
                "collision_rate": round(run.ended_crashes / len(run.ended_returns), 5),
            }
        )
    run.ended_returns, run.ended_crashes = [], 0
    last = run.curve[-1] if run.curve else None
    return f"return {last['return']:.2f}, collisions {last['collision_rate']:.1%}" if last else ""


def _checkpoint(run: _Run) -> None:
    """Save what :func:`_resume` takes up; ``state.pt`` last, so that a checkpoint without it is not one."""
    folder = run.checkpoint_dir
    folder.mkdir(parents=True, exist_ok=True)
    run.sim.save_state(folder / "simulator.npz")
    tmp = folder / "replay.tmp.npz"
    arrays: dict[str, Any] = {**run.replay.arrays(), **run.windows.arrays(), "obs_now": run.obs}
    np.savez(tmp, **arrays)
    tmp.replace(folder / "replay.npz")
    atomic_write_json(folder / "curve.json", run.curve)
    meta = {
        "algo": run.job.algo,
        "env": run.job.env,
        "seed": run.job.seed,
        "options": run.opts,
        "steps": run.done_steps,
        "episodes": run.episodes,
        "updates": run.updates,
        "size": run.replay.size,
        "position": run.replay.position,
        "returns": run.returns.tolist(),
        "ended_returns": run.ended_returns,
        "ended_crashes": run.ended_crashes,
        "train_seconds": run.seconds(),
    }
    state = {
        "meta": meta,
        "net": run.net.state_dict(),
        "target": run.target.state_dict(),
        "optimiser": run.optimiser.state_dict(),
        "explore": run.explore.bit_generator.state,
        "sample": run.sample.get_state(),
    }
    tmp_state = folder / "state.pt.tmp"
    torch.save(state, tmp_state)
    tmp_state.replace(folder / "state.pt")
    run.last_checkpoint = time.perf_counter()


def _resume(run: _Run, total: int) -> None:
    """Take up the run where its checkpoint left it; refused if it is another run's or its budget is spent."""
    job, folder = run.job, run.checkpoint_dir
    state = torch.load(folder / "state.pt", map_location="cpu", weights_only=False)
    meta = state["meta"]
    # as training keys compare them: an option added since the checkpoint was written counts at its default
    given, options = DqnBatchedOptions.keyed(meta["options"]), DqnBatchedOptions.keyed(run.opts)
    if (meta["algo"], meta["env"], meta["seed"], given) != (job.algo, job.env, job.seed, options):
        raise CheckpointError(
            f"the checkpoint in {run.out} is of another run ({meta['algo']} on {meta['env']}, seed {meta['seed']})."
        )
    run.net.load_state_dict(state["net"])
    run.target.load_state_dict(state["target"])
    run.optimiser.load_state_dict(state["optimiser"])
    run.explore.bit_generator.state = state["explore"]
    run.sample.set_state(state["sample"])
    run.sim.load_state(folder / "simulator.npz")
    with np.load(folder / "replay.npz") as data:
        for name in ("obs", "act", "ret", "nxt", "ended", "discount"):
            getattr(run.replay, name)[:] = data[name]
        run.windows.obs[:], run.windows.act[:] = data["w_obs"], data["w_act"]
        run.windows.rew[:], run.windows.length[:] = data["w_rew"], data["w_length"]
        run.obs = data["obs_now"].copy()
    run.replay.size, run.replay.position = meta["size"], meta["position"]
    run.done_steps, run.episodes, run.updates = meta["steps"], meta["episodes"], meta["updates"]
    run.seconds_before = meta["train_seconds"]
    run.returns[:] = meta["returns"]
    run.ended_returns, run.ended_crashes = list(meta["ended_returns"]), int(meta["ended_crashes"])
    run.curve = read_json(folder / "curve.json", "training curve")
    if run.done_steps >= total:
        raise CheckpointError(f"{run.out} has already trained {run.done_steps} of {total} steps.")


def _finish(run: _Run, total: int) -> tuple[BatchedDqnPolicy, dict]:
    """Save the policy, its curve and sidecar, and a checkpoint a longer budget goes on from (``--resume``); the
    policy loaded back, the summary."""
    job, sim, out = run.job, run.sim, run.out
    train_seconds = run.seconds()
    description = {
        "observation_space": {"type": "Box", "shape": list(sim.single_observation_space.shape)},
        "action_space": {"type": "Discrete", "n": run.actions},
        "inputs": run.inputs,
        "n": run.actions,
        "hidden": list(run.opts["net_arch"]),
        "encoder": run.opts["encoder"],
    }
    if run.opts["encoder"] != "mlp":
        description["encoder_layout"] = describe(Layout.of(sim))
    BatchedDqnPolicy(run.net, description).save(out)
    atomic_write_json(out / "curve.json", run.curve)
    summary = write_run(
        job, run.opts, description, copy.deepcopy(run.overrides), run.done_steps, train_seconds, run.episodes, total
    )
    summary["updates"] = run.updates
    _checkpoint(run)
    return load(out, read_json(out / "policy.json", "model sidecar")), summary


__all__ = ["STEPS", "BatchedDqnPolicy", "load", "resolve", "train"]
