"""Observation encoders of the batched learners (the option ``encoder`` of ``ppo-batched`` and ``dqn-batched``).

The Kinematics observation is a list of vehicles: the ego's row first, then the others (nearest first), rows of
zeros (presence 0) where there are fewer; after them come the rows the observation extras append
(:mod:`navtactic.highway.extras`), which are not vehicles. An MLP over the flattened list (``mlp``, the default)
sees each slot of the list apart, so it has to learn a vehicle anew for every slot it may take; highway-env's
documentation recommends attention instead (Leurent and Mercier 2019, "Social attention for autonomous
decision-making in dense traffic"; rl-agents' ``EgoAttentionNetwork``):

- ``attention``: each vehicle row, the ego's too, embedded by one small MLP (:data:`EMBED`, ReLU); the ego's
  embedding is the query of :data:`HEADS` heads over the keys and values of every row's embedding, the absent
  vehicles' masked out; the heads' result, combined by a linear layer, the ego's embedding and the extras' rows
  (flattened) go into the learner's hidden layers.
- ``deepsets``: the other vehicles' rows embedded by one small MLP and averaged over those present; the average,
  the ego's row and the extras' rows go into the hidden layers.

Both give the same for any order of the other vehicles' rows, and an absent vehicle's row changes nothing. The
presence column is the mask (an observation without one has every row present). ``ppo-batched`` normalises its
observations by running statistics per element; with an encoder the network takes them shared
(:func:`shared_statistics`): one mean and variance per feature over the other vehicles' slots, and the presence
column as it is, so that the order of the rows still does not matter and the mask reads presence.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from navtactic.errors import PolicyFileError

if TYPE_CHECKING:
    from pathlib import Path

    from navtactic.highway.sim.simulator import BatchedHighway

ENCODERS = ("mlp", "attention", "deepsets")
"""The encoders by name; ``mlp`` is the flattened observation as it is."""
EMBED = [64, 64]
"""The layers of the per-vehicle embedding (rl-agents' ``EgoAttentionNetwork``)."""
HEADS = 4
"""The attention heads (rl-agents')."""


@dataclass(frozen=True)
class Layout:
    """How a flattened observation is laid out: ``vehicles`` rows of ``features`` columns (the ego's first), then
    ``extras`` rows of the observation extras; ``presence`` is the presence feature's column (None: no such
    feature, every row counts as a vehicle)."""

    vehicles: int
    features: int
    extras: int = 0
    presence: int | None = 0

    @property
    def inputs(self) -> int:
        """The length of the flattened observation."""
        return (self.vehicles + self.extras) * self.features

    @classmethod
    def of(cls, sim: BatchedHighway) -> Layout:
        """The layout of the batched simulator's observation."""
        features = list(sim.features)
        presence = features.index("presence") if "presence" in features else None
        return cls(int(sim.rows), len(features), int(sim.extra_rows), presence)


def describe(layout: Layout) -> dict:
    """What a policy's sidecar records of its encoder beside its name (the model's ``encoder_layout``): the
    layout and the sizes, so that the loader builds the same network."""
    return {**asdict(layout), "embed": list(EMBED), "heads": HEADS}


def from_description(description: dict, directory: Path, kind: str) -> tuple[str, Layout | None, list[int], int]:
    """The encoder a policy's sidecar model ``description`` records: its name, layout and sizes (``mlp``, with no
    layout, where the sidecar says nothing, as those saved before the option had it); a PolicyFileError when the
    sidecar names one that does not exist or describes it wrong."""
    name = description.get("encoder", "mlp")
    if name not in ENCODERS:
        raise PolicyFileError(
            f"{directory}'s sidecar names the {kind} encoder {name!r}, which is none of {', '.join(ENCODERS)}."
        )
    if name == "mlp":
        return name, None, list(EMBED), HEADS
    spec: Any = description.get("encoder_layout")
    try:
        presence = None if spec["presence"] is None else int(spec["presence"])
        layout = Layout(int(spec["vehicles"]), int(spec["features"]), int(spec["extras"]), presence)
        embed, heads = [int(size) for size in spec["embed"]], int(spec["heads"])
    except (KeyError, TypeError, ValueError):
        layout, embed, heads = None, [], 0
    sizes = bool(embed) and min(embed) > 0 and heads > 0 and embed[-1] % heads == 0
    if layout is None or not sizes or layout.inputs != int(description.get("inputs", -1)):
        raise PolicyFileError(f"{directory}'s sidecar does not describe the layout of its {name} encoder.")
    return name, layout, embed, heads


def _embedding(features: int, sizes: list[int]) -> nn.Sequential:
    """The per-row MLP: ReLU after each layer (PyTorch's default initialisation, as rl-agents')."""
    layers: list[nn.Module] = []
    for a, b in zip([features, *sizes[:-1]], sizes, strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


class _Encoder(nn.Module):
    """An encoder of the flattened observation (B, inputs) into (B, :attr:`out`) features."""

    out: int

    def __init__(self, layout: Layout) -> None:
        super().__init__()
        self.layout = layout

    def split(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The vehicle rows (B, vehicles, features), the extras' rows flattened (B, extras x features) and which
        vehicles are present (B, vehicles; the ego always)."""
        vehicles, features = self.layout.vehicles, self.layout.features
        rows = x[:, : vehicles * features].reshape(x.shape[0], vehicles, features)
        extras = x[:, vehicles * features :]
        if self.layout.presence is None:
            present = torch.ones(rows.shape[:2], dtype=torch.bool)
        else:
            present = rows[:, :, self.layout.presence] >= 0.5
        present = torch.cat([torch.ones_like(present[:, :1]), present[:, 1:]], dim=1)
        return rows, extras, present


class EgoAttention(_Encoder):
    """The ego's embedding attending to every vehicle's (rl-agents' ``EgoAttention``): see the module's docstring."""

    def __init__(self, layout: Layout, embed: list[int], heads: int) -> None:
        super().__init__(layout)
        size = embed[-1]
        if size % heads:
            raise ValueError(f"an embedding of {size} does not split into {heads} heads")
        self.heads = heads
        self.embed = _embedding(layout.features, embed)
        self.query = nn.Linear(size, size, bias=False)
        self.key = nn.Linear(size, size, bias=False)
        self.value = nn.Linear(size, size, bias=False)
        self.combine = nn.Linear(size, size, bias=False)
        self.out = 2 * size + layout.extras * layout.features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        rows, extras, present = self.split(x)
        e = self.embed(rows)  # (B, V, E)
        b, v, size = e.shape
        h, d = self.heads, size // self.heads
        query = self.query(e[:, 0]).reshape(b, 1, h, d)
        key = self.key(e).reshape(b, v, h, d)
        value = self.value(e).reshape(b, v, h, d)
        scores = (query * key).sum(dim=-1) / float(np.sqrt(d))  # (B, V, h): products of a few numbers, no bmm
        scores = scores.masked_fill(~present[:, :, None], float("-inf"))  # the ego is never masked
        attended = (torch.softmax(scores, dim=1)[..., None] * value).sum(dim=1).reshape(b, size)
        return torch.cat([self.combine(attended), e[:, 0], extras], dim=1)


class DeepSets(_Encoder):
    """The other vehicles' embeddings averaged over those present, beside the ego's row (see the module's
    docstring)."""

    def __init__(self, layout: Layout, embed: list[int]) -> None:
        super().__init__(layout)
        self.embed = _embedding(layout.features, embed)
        self.out = embed[-1] + layout.features + layout.extras * layout.features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        rows, extras, present = self.split(x)
        others = self.embed(rows[:, 1:])  # (B, V - 1, E)
        weight = present[:, 1:, None].to(others.dtype)
        pooled = (others * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
        return torch.cat([pooled, rows[:, 0], extras], dim=1)


def encoder(name: str, layout: Layout, embed: list[int] | None = None, heads: int = HEADS) -> _Encoder:
    """The encoder ``name`` (``attention`` or ``deepsets``) of observations of ``layout``."""
    sizes = list(EMBED if embed is None else embed)
    if name == "attention":
        return EgoAttention(layout, sizes, heads)
    if name == "deepsets":
        return DeepSets(layout, sizes)
    raise ValueError(f"no encoder {name!r}")


def shared_statistics(layout: Layout, mean: np.ndarray, var: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean and standard deviation an encoder normalises with, from the running per-element ``mean`` and
    ``var`` of the flattened observations: the other vehicles' slots share one mean and variance per feature (the
    statistics of all their rows together), the presence column of the vehicle rows is left as it is (mean 0,
    standard deviation 1); the ego's row and the extras keep their own."""
    mean, var = np.array(mean, dtype=np.float64), np.array(var, dtype=np.float64)
    cells = layout.vehicles * layout.features
    m, s = mean[:cells].reshape(layout.vehicles, layout.features), var[:cells].reshape(layout.vehicles, -1)
    if layout.vehicles > 1:  # each slot holds as many rows: the pooled variance is the slots' mean one and spread
        pooled = m[1:].mean(axis=0)
        s[1:] = (s[1:] + (m[1:] - pooled) ** 2).mean(axis=0)
        m[1:] = pooled
    mean[:cells], var[:cells] = m.reshape(-1), s.reshape(-1)
    std = np.sqrt(var + 1e-8)
    if layout.presence is not None:
        at = np.arange(layout.vehicles) * layout.features + layout.presence
        mean[at], std[at] = 0.0, 1.0
    return mean, std


__all__: list[Any] = [
    "EMBED",
    "ENCODERS",
    "HEADS",
    "DeepSets",
    "EgoAttention",
    "Layout",
    "describe",
    "encoder",
    "from_description",
    "shared_statistics",
]
