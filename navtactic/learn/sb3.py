"""stable-baselines3 models saved and loaded without pickle: the policy's ``state_dict`` plus JSON.

SB3's own ``.zip`` carries cloudpickled objects (loading one can run code). Here a model is saved as
``model.pt``, its policy's ``state_dict`` (tensors only, read back with ``weights_only=True``), and a
JSON description (:func:`describe`): the algorithm, the policy's constructor arguments and the
observation and action spaces. :func:`rebuild_policy` constructs the same SB3 policy from that JSON
and loads the weights, so a loaded policy acts exactly as the trained one did.

The training state for resuming (optimizers, replay buffer, counters, generators) is a checkpoint of
its own (:func:`save_checkpoint`), in the same pickle-free formats: torch tensors and numpy arrays.
"""

from __future__ import annotations

import importlib
import json
import os
import pickle  # only for the error type of torch.load(weights_only=True)
import random
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
import torch
from gymnasium import spaces

from navtactic.artifacts import atomic_write
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.policies import BasePolicy

ALGORITHMS = {
    "SAC": "stable_baselines3:SAC",
    "TD3": "stable_baselines3:TD3",
    "PPO": "stable_baselines3:PPO",
    "DQN": "stable_baselines3:DQN",
    "DoubleDQN": "navtactic.learn.double_dqn:DoubleDQN",
}
WEIGHTS = "model.pt"


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    if name not in ALGORITHMS:
        raise NavtacticError(f"unknown SB3 algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}.")
    module, attr = ALGORITHMS[name].split(":")
    return getattr(importlib.import_module(module), attr)


def _bound(values: np.ndarray):
    flat = np.asarray(values, dtype=np.float64).ravel()
    as_json = [v if np.isfinite(v) else ("inf" if v > 0 else "-inf") for v in flat.tolist()]
    return as_json[0] if len(set(map(str, as_json))) == 1 else as_json


def _unbound(value, shape: tuple[int, ...], dtype) -> np.ndarray:
    values = np.asarray([float(v) for v in (value if isinstance(value, list) else [value])], dtype=np.float64)
    return (
        np.broadcast_to(values.reshape(-1) if values.size > 1 else values, (int(np.prod(shape)),))
        .reshape(shape)
        .astype(dtype)
    )


def space_to_json(space: spaces.Space) -> dict:
    """A Box or Discrete space as JSON (infinite bounds as ``"inf"``; equal bounds as one number)."""
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": str(space.dtype),
            "low": _bound(space.low),
            "high": _bound(space.high),
        }
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n)}
    raise NavtacticError(f"a {type(space).__name__} space cannot be saved; only Box and Discrete spaces.")


def space_from_json(data: dict) -> spaces.Space:
    if data.get("type") == "Box":
        shape, dtype = tuple(data["shape"]), np.dtype(data["dtype"])
        return spaces.Box(
            low=_unbound(data["low"], shape, dtype), high=_unbound(data["high"], shape, dtype), shape=shape, dtype=dtype
        )
    if data.get("type") == "Discrete":
        return spaces.Discrete(int(data["n"]))
    raise NavtacticError(f"unknown space in a model description: {data!r}.")


def describe(model, algorithm: str, policy_kwargs: dict) -> dict:
    """The JSON that, with the weights, rebuilds ``model``'s policy."""
    return {
        "algorithm": algorithm,
        "policy_kwargs": policy_kwargs,
        "observation_space": space_to_json(model.observation_space),
        "action_space": space_to_json(model.action_space),
    }


def save_policy_weights(policy, directory: Path) -> None:
    """An SB3 policy's ``state_dict`` as ``model.pt`` in ``directory`` (through a file object, so the archive's
    inner name, and so the file's bytes, do not depend on the temporary file's name)."""

    def write(path: Path) -> None:
        with open(path, "wb") as f:
            torch.save(policy.state_dict(), f)

    atomic_write(Path(directory) / WEIGHTS, write)


def rebuild_policy(directory: Path, description: dict) -> BasePolicy:
    """The SB3 policy of :func:`describe`'s JSON with the weights of ``directory``, in evaluation mode."""
    cls = algorithm_class(description["algorithm"])
    policy_cls = cls.policy_aliases["MlpPolicy"]
    policy = policy_cls(
        space_from_json(description["observation_space"]),
        space_from_json(description["action_space"]),
        lambda _: 0.0,
        **_policy_kwargs(description["policy_kwargs"]),
    )
    path = Path(directory) / WEIGHTS
    if not path.is_file():
        raise PolicyFileError(f"{directory} has no {WEIGHTS}; it is not a saved SB3 model.")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        policy.load_state_dict(state)
    except (RuntimeError, ValueError, OSError, EOFError, pickle.UnpicklingError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise PolicyFileError(f"{path} does not hold this model's weights ({first[:160]}).") from None
    policy.set_training_mode(False)
    return policy


def _policy_kwargs(data: dict) -> dict:
    out = dict(data)
    if "activation_fn" in out:
        out["activation_fn"] = getattr(torch.nn, out["activation_fn"])
    return out


# --- training state, for resuming -------------------------------------------------------------------

_COUNTERS = ("num_timesteps", "_n_updates", "_episode_num", "_n_calls")
_BUFFER = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_checkpoint(model, directory: Path, extra: dict, files: dict | None = None) -> None:
    """Everything an off-policy SB3 model needs to continue training: parameters and optimizers
    (:meth:`get_parameters`), counters, the replay buffer's arrays and the generators' states.

    ``files`` maps more file names to functions that write them (given the path). The files are written
    into ``<directory>.new`` and that folder then takes the place of ``directory``, so a kill at any
    moment leaves one whole checkpoint (:func:`checkpoint_dir`)."""
    final = Path(directory)
    directory = final.with_name(final.name + ".new")
    if directory.exists():
        shutil.rmtree(directory)
    directory.mkdir(parents=True)
    _, variables = model._get_torch_save_params()
    state = {
        "params": model.get_parameters(),
        "torch_rng": torch.get_rng_state(),
        "variables": {name: _attr(model, name).detach().clone() for name in variables},
    }
    atomic_write(directory / "state.pt", lambda p: torch.save(state, p))
    buffer = model.replay_buffer
    arrays = {name: getattr(buffer, name) for name in _BUFFER}
    atomic_write(directory / "buffer.npz", lambda p: _savez(p, arrays))
    # the legacy tuple, numpy's default (its stubs give the default as the dict form)
    np_state = cast(tuple[str, np.ndarray, int, int, float], np.random.get_state())
    meta = {
        "counters": {c: int(getattr(model, c)) for c in _COUNTERS if hasattr(model, c)},
        "buffer": {"pos": int(buffer.pos), "full": bool(buffer.full)},
        "numpy_rng": [np_state[0], np_state[1].tolist(), *map(int, np_state[2:4]), float(np_state[4])],
        "python_rng": _python_state(),
        "action_space_rng": model.action_space.np_random.bit_generator.state,
        **extra,
    }
    if getattr(model, "exploration_rate", None) is not None:
        meta["exploration_rate"] = float(model.exploration_rate)
    for name, write in (files or {}).items():
        atomic_write(directory / name, write)
    atomic_write(directory / "checkpoint.json", lambda p: p.write_text(json.dumps(meta), encoding="utf-8"))
    if final.exists():
        shutil.rmtree(final)
    os.replace(directory, final)


def checkpoint_dir(directory: Path) -> Path | None:
    """The whole checkpoint of :func:`save_checkpoint` at ``directory`` (or in its ``.new`` folder, when a
    kill came between removing the old one and renaming the new one); None if there is none."""
    directory = Path(directory)
    if (directory / "checkpoint.json").is_file():
        return directory
    new = directory.with_name(directory.name + ".new")
    if not directory.exists() and (new / "checkpoint.json").is_file():
        return new
    return None


def _attr(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def _savez(path: Path, arrays: dict) -> None:
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def _python_state() -> list:
    version, internal, gauss = random.getstate()
    return [version, list(internal), gauss]


def load_checkpoint(model, directory: Path) -> dict:
    """Put a :func:`save_checkpoint` back into a freshly built ``model``; return its ``extra`` fields."""
    found = checkpoint_dir(directory)
    if found is None:
        raise CheckpointError(f"{Path(directory).parent} has no checkpoint to resume from.")
    directory = found
    try:
        meta = json.loads((directory / "checkpoint.json").read_text(encoding="utf-8"))
        state = torch.load(directory / "state.pt", map_location="cpu", weights_only=True)
        with np.load(directory / "buffer.npz", allow_pickle=False) as data:
            arrays = {name: data[name] for name in _BUFFER}
    except (OSError, ValueError, KeyError, RuntimeError, EOFError, pickle.UnpicklingError) as exc:
        raise CheckpointError(
            f"the checkpoint in {directory} cannot be read ({type(exc).__name__}); start afresh without --resume."
        ) from None
    model.set_parameters(state["params"], exact_match=True)
    with torch.no_grad():
        for name, value in state["variables"].items():
            _attr(model, name).copy_(value)
    torch.set_rng_state(state["torch_rng"])
    buffer = model.replay_buffer
    for name, values in arrays.items():
        if getattr(buffer, name).shape != values.shape:
            raise CheckpointError(f"the checkpoint in {directory} has a replay buffer of another shape.")
        getattr(buffer, name)[...] = values
    buffer.pos, buffer.full = meta["buffer"]["pos"], meta["buffer"]["full"]
    for name, value in meta["counters"].items():
        setattr(model, name, value)
    n = meta["numpy_rng"]
    np.random.set_state((n[0], np.asarray(n[1], dtype=np.uint32), n[2], n[3], n[4]))
    version, internal, gauss = meta["python_rng"]
    random.setstate((version, tuple(internal), gauss))
    model.action_space.np_random.bit_generator.state = meta["action_space_rng"]
    if "exploration_rate" in meta:
        model.exploration_rate = meta["exploration_rate"]
    return meta
