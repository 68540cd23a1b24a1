"""Deep Q-learning on the grid task: the thesis's Algorithm 1 as written, and our fast batched DQN.

``dqn-thesis`` follows thesis 3.3 and Figure 3.5 step by step: online, one SGD step per transition,
no replay and no target network. ``dqn`` is our best learner for the task: it plays ε-greedily on
thousands of training grids at once; every grid is a state, so its replay is the set of visited
states, sampled by their Bellman error; it backs up all four actions of each sampled state through
the known, deterministic grid dynamics (a full Bellman backup instead of the sampled one) against a
target network kept as a table over all states; its network reads the grid around the player
(:class:`EgoView`); Adam with a cosine learning-rate decay.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from navtactic.artifacts import atomic_write
from navtactic.errors import NavtacticError, PolicyFileError
from navtactic.grid.metrics import evaluate, format_rate
from navtactic.grid.options import DqnOptions, DqnThesisOptions
from navtactic.grid.world import GridSpec, GridWorld, border_inputs
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import torch_run, torch_settings

if TYPE_CHECKING:
    from navtactic.grid.job import GridTrainJob


class EgoView(nn.Module):
    """A fixed re-indexing of the observation around the player (no weights).

    The wall, minus and plus layers are shifted so that the player sits in the middle of a
    ``(2h-1) x (2w-1)`` canvas; cells outside the grid read 0. A move's value depends on where the
    items are relative to the player, so an MLP on this view learns one rule for all player cells.
    """

    index: torch.Tensor

    def __init__(self, height: int, width: int, keep_flat: bool = False) -> None:
        super().__init__()
        self.cells, self.keep_flat = height * width, keep_flat
        ch, cw = 2 * height - 1, 2 * width - 1
        index = torch.full((self.cells, ch * cw), self.cells, dtype=torch.long)  # self.cells -> the zero pad
        for p in range(self.cells):
            pr, pc = divmod(p, width)
            for i in range(ch):
                for j in range(cw):
                    r, c = pr + i - (height - 1), pc + j - (width - 1)
                    if 0 <= r < height and 0 <= c < width:
                        index[p, i * cw + j] = r * width + c
        self.register_buffer("index", index, persistent=False)
        self.out_features = 3 * ch * cw + (4 * self.cells if keep_flat else 0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        n = obs.shape[0]
        layers = obs.view(n, 4, self.cells)
        items = torch.cat([layers[:, 1:], obs.new_zeros(n, 3, 1)], dim=2)
        where = self.index[layers[:, 0].argmax(dim=1)]
        ego = torch.gather(items, 2, where.unsqueeze(1).expand(n, 3, where.shape[1])).reshape(n, -1)
        return torch.cat([ego, obs], dim=1) if self.keep_flat else ego


class ItemsOnly(nn.Module):
    """Clears the border cells of the wall layer (no weights): each item layer then holds its items only,
    as thesis 3.3 encodes a grid ("all values are set to zero except the used item")."""

    keep: torch.Tensor

    def __init__(self, spec: GridSpec) -> None:
        super().__init__()
        keep = torch.ones(4 * spec.cells)
        keep[torch.from_numpy(border_inputs(spec))] = 0.0
        self.register_buffer("keep", keep, persistent=False)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs * self.keep


class QNet(nn.Module):
    """An MLP from the observation to one Q-value per action: ReLU hidden layers, identity output.

    ``view='flat'`` reads the 144 values as they are (the thesis's network); ``view='ego'`` puts an
    :class:`EgoView` in front; ``view='both'`` feeds the egocentric and the flat values side by side.
    """

    def __init__(
        self,
        inputs: int,
        hidden: list[int],
        outputs: int = 4,
        view: str = "flat",
        grid: tuple[int, int] = (6, 6),
        init: str = "xavier",
        border: bool = True,
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = [] if border else [ItemsOnly(GridSpec(height=grid[0], width=grid[1]))]
        if view in ("ego", "both"):
            ego = EgoView(*grid, keep_flat=view == "both")
            layers.append(ego)
            inputs = ego.out_features
        elif view != "flat":
            raise NavtacticError(f"unknown network view {view!r}; choose flat, ego or both.")
        sizes = [inputs, *hidden]
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [nn.Linear(a, b), nn.ReLU()]
        layers.append(nn.Linear(sizes[-1], outputs))
        self.layers = nn.Sequential(*layers)
        for m in self.layers:
            if isinstance(m, nn.Linear) and init == "xavier":  # tiny-dnn's defaults: Xavier-uniform, zero biases
                nn.init.xavier_uniform_(m.weight)
                nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def build_net(spec: GridSpec, config: dict) -> QNet:
    """The Q-network a config describes, for a grid spec (one place for training and loading)."""
    return QNet(
        spec.obs_size,
        list(config.get("hidden", [150, 200])),
        view=config.get("view", "flat"),
        grid=(spec.height, spec.width),
        init=config.get("init", "xavier"),
        border=config.get("border", True),
    )  # policies saved before the option saw the border


class QPolicy:
    """A greedy policy over a Q-network; saved as a torch ``state_dict``."""

    WEIGHTS = "qnet.pt"

    def __init__(self, kind: str, spec: GridSpec, config: dict, net: QNet) -> None:
        self.kind, self.spec, self.config, self.net = kind, spec, config, net

    @torch.no_grad()
    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q-values ``(n, 4)``, computed on the threads the learner trained with (the same numbers
        whatever the process's torch settings)."""
        with torch_settings(int(self.config.get("threads", 1))):
            return self.net(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.q_values(obs).argmax(axis=1)

    def save(self, directory: Path) -> None:
        def write(path: Path) -> None:
            with open(path, "wb") as f:  # a file object: the archive's inner name does not depend on the path
                torch.save(self.net.state_dict(), f)

        atomic_write(Path(directory) / self.WEIGHTS, write)


def load(directory: Path, sidecar: dict) -> QPolicy:
    """Load a DQN policy folder written by :meth:`QPolicy.save` and its sidecar."""
    spec = GridSpec.from_dict(sidecar["grid_spec"])
    config = sidecar.get("config", {})
    path = Path(directory) / QPolicy.WEIGHTS
    if not path.is_file():
        raise PolicyFileError(f"{directory} has no {QPolicy.WEIGHTS}; it is not a complete DQN policy folder.")
    net = build_net(spec, config)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        net.load_state_dict(state)
    except Exception as exc:  # torch raises many types for foreign or corrupt files
        raise PolicyFileError(
            f"{path} is not a DQN state_dict for a {spec.height}x{spec.width} grid "
            f"with hidden layers {config.get('hidden')} ({exc.__class__.__name__})."
        ) from None
    net.eval()
    return QPolicy(sidecar["kind"], spec, config, net)


def _optimizer(name: str, params, lr: float) -> torch.optim.Optimizer:
    return {
        "sgd": lambda: torch.optim.SGD(params, lr=lr),
        "momentum": lambda: torch.optim.SGD(params, lr=lr, momentum=0.9),
        "adam": lambda: torch.optim.Adam(params, lr=lr),
        "rmsprop": lambda: torch.optim.RMSprop(params, lr=lr),
        "adagrad": lambda: torch.optim.Adagrad(params, lr=lr),
    }[name]()


class TinyDnnFit(torch.optim.Optimizer):
    """tiny-dnn 1.0's optimisers as its ``network::fit`` runs them when it is called once per transition.

    ``fit`` calls ``optimizer.reset()`` before its first batch, and ``reset`` clears every per-weight state
    (momentum's velocity, RMSprop's and adagrad's squared gradients, Adam's moments), so each transition's
    update starts from zero state. Adam's bias-correction powers ``b1_t`` and ``b2_t`` are not part of that
    state: they start at b1 and b2 and decay after every ``update`` call, which tiny-dnn makes once per
    weight and once per bias vector of each layer (six a step for three layers). The formulas and defaults
    are those of tiny-dnn's ``optimizer.h`` (2017-2018): momentum mu 0.9 (with a cleared velocity it is
    plain gradient descent), RMSprop mu 0.99, eps 1e-8 everywhere, Adam b1 0.9, b2 0.999. The parameters
    are visited in tiny-dnn's order: layer by layer, the weights before the bias.
    """

    def __init__(self, params, kind: str, lr: float) -> None:
        super().__init__(params, {"lr": lr})
        self.kind = kind
        self.b1_t, self.b2_t = 0.9, 0.999

    @torch.no_grad()
    def step(self, closure: None = None) -> None:  # type: ignore[override]  # tiny-dnn's fit takes no closure
        eps = 1e-8
        for group in self.param_groups:
            lr = group["lr"]
            for p in group["params"]:
                if p.grad is None:
                    continue
                g = p.grad
                if self.kind in ("sgd", "momentum"):
                    p.add_(g, alpha=-lr)  # as torch.optim.SGD computes it
                elif self.kind == "rmsprop":  # g2 = mu * 0 + (1 - mu) dW^2
                    p.sub_(lr * g / torch.sqrt(0.01 * g * g + eps))
                elif self.kind == "adagrad":  # g2 = 0 + dW^2
                    p.sub_(lr * g / (g.abs() + eps))
                else:  # adam: mt = (1 - b1) dW, vt = (1 - b2) dW^2 from cleared moments
                    mt, vt = 0.1 * g, 0.001 * g * g
                    p.sub_(lr * (mt / (1.0 - self.b1_t)) / torch.sqrt(vt / (1.0 - self.b2_t) + eps))
                    self.b1_t *= 0.9
                    self.b2_t *= 0.999


# ---------------------------------------------------------------------------------------------------
# dqn-thesis: Algorithm 1 / Figure 3.5
# ---------------------------------------------------------------------------------------------------
def train_thesis(job: GridTrainJob, world: GridWorld, train: np.ndarray, test: np.ndarray) -> tuple[QPolicy, dict]:
    """Trainer registered for dqn-thesis: Algorithm 1 (:func:`_train_thesis`) inside the run's torch scope."""
    cfg = DqnThesisOptions.resolve(job.options, "dqn-thesis")
    # -- seeding: the network's initial weights from torch's generator (scoped to the run), all play
    # from a numpy Generator; one thread (one-sample steps: threads only add overhead)
    with torch_run(job.seed, threads=1):
        return _train_thesis(job, cfg, np.random.default_rng(job.seed), world, train, test)


def _train_thesis(
    job: GridTrainJob, cfg: dict, rng: np.random.Generator, world: GridWorld, train: np.ndarray, test: np.ndarray
) -> tuple[QPolicy, dict]:
    """Algorithm 1: for each training grid, play up to 10 steps, one SGD step per transition."""
    net = build_net(world.spec, cfg)
    opt = (
        TinyDnnFit(net.parameters(), cfg["optimizer"], cfg["lr"])
        if cfg["fit_reset"]
        else _optimizer(cfg["optimizer"], net.parameters(), cfg["lr"])
    )
    loss_fn = nn.MSELoss()  # tiny-dnn's mse: mean over the 4 outputs
    policy = QPolicy("dqn-thesis", world.spec, cfg, net)
    gamma, eps = cfg["gamma"], cfg["epsilon_start"]
    eps_step = 1.0 / len(train)  # step 10: ε falls by 1/7,500 per grid
    curve, losses, unsolved_train, seen = [], [], 0, 0
    start = time.perf_counter()
    total = cfg["epochs"] * len(train)
    with TrainingProgress(job.progress, "dqn-thesis", total) as bar:
        for _epoch in range(cfg["epochs"]):
            for g in rng.permutation(train) if cfg["order"] == "shuffled" else np.sort(train):
                for _repeat in range(cfg["max_repeats"]):
                    pos, steps, solved = world.player[g], 0, False
                    state = torch.from_numpy(world.observe(np.array([g]), np.array([pos])))
                    while True:
                        qval = net(state)  # step 1: Qval = φ(s_t)
                        if rng.random() < eps:  # step 2: random action with probability ε
                            action = int(rng.integers(4))
                        else:
                            action = int(qval.argmax())
                        new, reward, term, trunc, hit_plus = world.step(  # steps 3-5
                            np.array([g]), np.array([pos]), np.array([action]), np.array([steps])
                        )
                        pos, steps, r = int(new[0]), steps + 1, float(reward[0])
                        state1 = torch.from_numpy(world.observe(np.array([g]), np.array([pos])))
                        if term[0]:  # step 7: terminal rewards are the update itself
                            update = r
                        else:  # steps 6-7: update = r + γ max newQ
                            with torch.no_grad():
                                update = r + gamma * float(net(state1).max())
                        target = qval.detach().clone()  # step 8: trainQ = Qval with the update at a_t
                        target[0, action] = update
                        loss = loss_fn(qval, target)  # step 9: one SGD step on (s_t, trainQ)
                        opt.zero_grad()
                        loss.backward()
                        opt.step()
                        losses.append(float(loss.detach()))
                        state = state1
                        if cfg["epsilon_decay"] == "step":
                            eps = max(cfg["epsilon_floor"], eps - eps_step)
                        if term[0] or trunc[0]:
                            solved = bool(hit_plus[0])
                            break
                    if solved:
                        break
                unsolved_train += not solved
                if cfg["epsilon_decay"] == "grid":
                    eps = max(cfg["epsilon_floor"], eps - eps_step)  # step 10
                seen += 1
                status = None
                if seen % cfg["curve_every"] == 0 or seen == total:
                    rate = evaluate(world, test, policy.act).solved_rate
                    curve.append(
                        {"grids_seen": seen, "solved_rate": rate, "mse": float(np.mean(losses[-2000:])), "epsilon": eps}
                    )
                    status = f"test {format_rate(rate, 1)}"
                bar.advance(status)
    net.eval()
    info = {
        "train_seconds": time.perf_counter() - start,
        "curve": curve,
        "sgd_steps": len(losses),
        "unsolved_in_training": unsolved_train,
        "mse_mean": float(np.mean(losses)),
    }
    return policy, info


# ---------------------------------------------------------------------------------------------------
# dqn: batched play, replay, full backups against a target table
# ---------------------------------------------------------------------------------------------------
class _Replay:
    """The states seen in play, each kept once, sampled in proportion to their Bellman error.

    A state of the grid task is a grid index, and with full backups a state's four targets follow
    from the state alone, so a repeated visit adds nothing: the replay is the set of visited states.
    Each time the target table is refreshed, every visited state's priority becomes its largest
    Bellman error raised to ``alpha`` (prioritised replay with exact, fresh priorities; ``alpha=0``
    samples uniformly); states first seen after a refresh wait for the next one.
    """

    def __init__(self, states: int, alpha: float) -> None:
        self.seen = np.zeros(states, dtype=bool)
        self.states = np.zeros(states, dtype=np.int64)
        self.size, self.alpha = 0, alpha
        self._cdf: np.ndarray | None = None

    def add(self, states: np.ndarray) -> None:
        new = np.unique(states[~self.seen[states]])
        self.seen[new] = True
        self.states[self.size : self.size + len(new)] = new
        self.size += len(new)

    def reprioritise(self, bellman_error: np.ndarray) -> None:
        """Priorities from the Bellman error ``(len(world), 4)`` of the current target table."""
        err = bellman_error[self.states[: self.size]].max(axis=1)
        self._cdf = np.cumsum((err + 1e-2) ** self.alpha)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self._cdf is None or self.alpha == 0:
            return self.states[rng.integers(self.size, size=n)]
        return self.states[np.searchsorted(self._cdf, rng.random(n) * self._cdf[-1], side="right")]


@torch.no_grad()
def _q_table(net: QNet, all_obs: torch.Tensor, chunk: int = 16384) -> np.ndarray:
    """Q-values of every grid (every state of the task) under ``net``."""
    return torch.cat([net(all_obs[i : i + chunk]) for i in range(0, len(all_obs), chunk)]).numpy()


def train_dqn(job: GridTrainJob, world: GridWorld, train: np.ndarray, test: np.ndarray) -> tuple[QPolicy, dict]:
    """Our fast DQN: ε-greedy play on all training grids at once, replay, full four-action backups.

    The target network is kept as a table of its Q-values over all states (one forward pass each
    time it is refreshed), so a Bellman target costs two table look-ups instead of network passes.
    """
    if world.spec.reward != "thesis":
        raise NavtacticError(
            "dqn learns the thesis reward only (the 'steps' reward depends on the step count, "
            "which is not part of the state); use dqn-thesis for it."
        )
    cfg = DqnOptions.resolve(job.options, "dqn")
    # -- seeding: the network's initial weights from torch's generator (scoped to the run), all play
    # and sampling from a numpy Generator
    with torch_run(job.seed, threads=cfg["threads"]):
        return _train_dqn(job, cfg, np.random.default_rng(job.seed), world, train, test)


def _train_dqn(
    job: GridTrainJob, cfg: dict, rng: np.random.Generator, world: GridWorld, train: np.ndarray, test: np.ndarray
) -> tuple[QPolicy, dict]:
    """The learning loop of :func:`train_dqn`: play, replay, backups, target refreshes, test curve."""
    loss_fn = {"huber": nn.functional.smooth_l1_loss, "mse": nn.functional.mse_loss}[cfg["loss"]]
    net = build_net(world.spec, cfg)
    opt = _optimizer(cfg["optimizer"], net.parameters(), cfg["lr"])
    updates = cfg["updates"]
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k: 0.5 * (1 + math.cos(math.pi * min(k, updates) / updates)))
    policy = QPolicy("dqn", world.spec, cfg, net)
    nxt, reward, terminal = world.transitions()
    all_obs = torch.from_numpy(world.observe(np.arange(len(world)), world.player))
    gamma = cfg["gamma"]
    replay = _Replay(len(world), cfg["priority_alpha"])

    def backup(table: np.ndarray, states) -> np.ndarray:  # r + γ max_a' Q(s', a'), all four actions
        boot = np.where(terminal[states], 0.0, table[np.maximum(nxt[states], 0)].max(axis=-1))
        return (reward[states] + gamma * boot).astype(np.float32)

    def refresh() -> np.ndarray:
        table = _q_table(net, all_obs)
        if replay.size:
            replay.reprioritise(np.abs(table - backup(table, slice(None))))
        return table

    n_env = cfg["envs"]
    env = rng.choice(train, size=n_env)
    env_steps = np.zeros(n_env, dtype=np.int64)
    eps_span = max(1, int(cfg["epsilon_fraction"] * updates))
    deadline = time.perf_counter() + 60 * cfg["minutes"] if cfg["minutes"] else math.inf
    curve, start, done_updates = [], time.perf_counter(), 0
    q_target = _q_table(net, all_obs)
    with TrainingProgress(job.progress, "dqn", updates) as bar:
        for k in range(updates):
            eps = max(
                cfg["epsilon_floor"],
                cfg["epsilon_start"] - (cfg["epsilon_start"] - cfg["epsilon_floor"]) * k / eps_span,
            )
            for _ in range(cfg["env_steps_per_update"]):  # play ε-greedily on the target table
                replay.add(env)
                actions = np.where(rng.random(n_env) < eps, rng.integers(4, size=n_env), q_target[env].argmax(1))
                env = nxt[env, actions]
                env_steps += 1
                reset = np.flatnonzero((env < 0) | (env_steps >= world.spec.max_steps))
                env[reset] = rng.choice(train, size=len(reset))
                env_steps[reset] = 0
            states = replay.sample(rng, cfg["batch"])  # learn: r + γ max_a' Q_target(s', a') for all a
            y = torch.from_numpy(backup(q_target, states))
            loss = loss_fn(net(all_obs[states]), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            done_updates = k + 1
            if done_updates % cfg["target_every"] == 0:
                q_target = refresh()
            status = None
            if done_updates % cfg["eval_every"] == 0 or done_updates == updates:
                rate = evaluate(world, test, policy.act).solved_rate
                curve.append(
                    {
                        "grids_seen": done_updates,
                        "x_label": "gradient updates",
                        "solved_rate": rate,
                        "loss": float(loss.detach()),
                        "epsilon": eps,
                        "seconds": time.perf_counter() - start,
                    }
                )
                status = f"test {format_rate(rate, 2)}"
            bar.advance(status)
            if time.perf_counter() > deadline:
                break
    net.eval()
    info = {
        "train_seconds": time.perf_counter() - start,
        "curve": curve,
        "updates": done_updates,
        "states_visited": replay.size,
    }
    return policy, info
