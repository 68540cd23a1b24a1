"""Golden trajectories: stock highway-env's side of the simulator's and the fast path's comparisons, recorded once.

The default tests compare the batched simulator (:mod:`navtactic.highway.sim`) and the fast path
(:mod:`navtactic.highway.fast`) with what stock highway-env did on the same seeds and actions, read from
the files under ``tests/data/highway/`` instead of running highway-env again. Each file is one
:data:`RECORDS` entry: the corridor's records hold the route's segments (in ``overrides``, in place of the
route), so that a test needs no SUMO network. Regenerate them (after anything that moves stock
highway-env's numbers: highway-env itself, the scenarios, the drivers, the tactical reward) with

    python -m tests.highway.golden              # every record
    python -m tests.highway.golden NAME [NAME]  # some of them

and check that they still equal live highway-env with ``pytest -m slow tests/highway``.
"""

from __future__ import annotations

import io
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navtactic.highway.drivers import ConstantAction

DATA = Path(__file__).resolve().parents[1] / "data" / "highway"

DROP = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}
"""tests/highway/test_corridor.py's network: 3 lanes, then 3 of which the left one ends, then 2."""
DRT = {"net": "DRT", "from": "143308562#2", "to": "318210389#0"}
"""The DRT example route: 1.5 km through Berlin-Adlershof, lanes that end at junctions."""
META = {"action": {"type": "DiscreteMetaAction"}, "policy_frequency": 1}
"""dqn-meta's action and frequency: highway-env's MDPVehicle changing lanes and target speeds at 1 Hz."""


@dataclass(frozen=True)
class Record:
    """What one golden file holds: ``kind`` of recording of ``scenario`` with ``overrides``, and its arguments."""

    kind: str
    """``trajectory`` (:func:`~navtactic.highway.bench.stock_trajectory`), ``paths``
    (:func:`~navtactic.highway.bench.path_record`), ``resets`` (the states after resets with ``seeds``,
    then one more reset without a seed), ``distribution`` (the states after resets with ``seeds``) or
    ``episodes`` (:func:`~navtactic.highway.evaluation.run_episode` rows of a steady policy) or ``drives``
    (IDM+MOBIL's episodes: each step's forward speed and lane speed limit, and how the episode ended)."""
    scenario: str
    overrides: dict | None = None
    args: dict = field(default_factory=dict)


RECORDS: dict[str, Record] = {
    # the batched simulator on the highways (tests/highway/sim/test_simulator.py)
    "trajectory-highway-fast-idm": Record("trajectory", "highway-fast", None, {"episodes": 1, "steps": 150}),
    "trajectory-highway-fast-random": Record(
        "trajectory", "highway-fast", None, {"episodes": 6, "steps": 150, "actions": "random"}
    ),
    "trajectory-highway-idm": Record("trajectory", "highway", None, {"episodes": 1, "steps": 60}),
    "trajectory-highway-random": Record(
        "trajectory", "highway", None, {"episodes": 2, "steps": 60, "actions": "random"}
    ),
    "trajectory-meta-1hz": Record(
        "trajectory", "highway-fast", META, {"episodes": 8, "steps": 40, "actions": "random", "first_seed": 10}
    ),
    "trajectory-meta-5hz": Record(
        "trajectory",
        "highway-fast",
        {**META, "policy_frequency": 5},
        {"episodes": 4, "steps": 40, "actions": "random", "first_seed": 10},
    ),
    "trajectory-meta-highway": Record(
        "trajectory",
        "highway",
        {"action": {"type": "DiscreteMetaAction", "target_speeds": [15, 20, 25, 30]}},
        {"episodes": 2, "steps": 40, "actions": "random", "first_seed": 10},
    ),
    "trajectory-meta-longitudinal": Record(
        "trajectory",
        "highway-fast",
        {"action": {"type": "DiscreteMetaAction", "lateral": False}},
        {"episodes": 2, "steps": 40, "actions": "random", "first_seed": 10},
    ),
    "trajectory-quantized": Record(
        "trajectory",
        "highway-fast",
        {"action": {"type": "DiscreteAction", "actions_per_axis": 5}},
        {"episodes": 4, "steps": 80, "actions": "random"},
    ),
    # the residual mode: random corrections on IDM+MOBIL's action (tests/highway/test_residual.py)
    "trajectory-highway-fast-residual": Record(
        "trajectory", "highway-fast", {"residual": 2.0}, {"episodes": 3, "steps": 150, "actions": "random"}
    ),
    "trajectory-quantized-residual": Record(
        "trajectory",
        "highway-fast",
        {"action": {"type": "DiscreteAction", "actions_per_axis": 5}, "residual": 0.3},
        {"episodes": 2, "steps": 80, "actions": "random", "first_seed": 3},
    ),
    "trajectory-corridor-drop-residual": Record(
        "trajectory",
        "corridor",
        {**DROP, "residual": 1.5},
        {"episodes": 3, "steps": 110, "actions": "random", "first_seed": 5},
    ),
    "resets-highway-fast": Record("resets", "highway-fast", None, {"seeds": [11, 12, 13]}),
    "resets-highway": Record("resets", "highway", None, {"seeds": [11, 12, 13]}),
    "resets-meta": Record(
        "resets",
        "highway-fast",
        {"action": {"type": "DiscreteMetaAction", "target_speeds": [10, 18, 26, 34]}},
        {"seeds": [11, 12, 13]},
    ),
    "distribution-highway-fast": Record("distribution", "highway-fast", None, {"seeds": list(range(120))}),
    "episodes-highway-fast-steady": Record(
        "episodes", "highway-fast", None, {"seeds": [21, 22, 23, 24, 25], "action": [0.4, 0.02]}
    ),
    # the batched simulator on the corridor (tests/highway/sim/test_corridor.py)
    "trajectory-corridor-lane-end": Record(
        "trajectory", "corridor", {**DROP, "initial_lane_id": 0}, {"episodes": 1, "steps": 150, "actions": "lane"}
    ),
    "trajectory-corridor-drop-random": Record(
        "trajectory", "corridor", DROP, {"episodes": 4, "steps": 60, "actions": "random"}
    ),
    "trajectory-corridor-a10-random": Record(
        "trajectory", "corridor", None, {"episodes": 3, "steps": 60, "actions": "random"}
    ),
    "trajectory-corridor-drop-idm": Record(
        "trajectory", "corridor", DROP, {"episodes": 1, "steps": 110, "first_seed": 5}
    ),
    "trajectory-corridor-a10-idm": Record("trajectory", "corridor", None, {"episodes": 1, "steps": 170}),
    "trajectory-corridor-drt-idm": Record(
        "trajectory", "corridor", {"route": DRT}, {"episodes": 1, "steps": 600, "first_seed": 1_000_003}
    ),
    "trajectory-corridor-drt-lights": Record(
        "trajectory", "corridor", {"route": DRT, "signals": True}, {"episodes": 1, "steps": 400, "first_seed": 2002}
    ),
    "trajectory-corridor-meta": Record(
        "trajectory",
        "corridor",
        {**DROP, "action": {"type": "DiscreteMetaAction"}},
        {"episodes": 3, "steps": 60, "actions": "random", "first_seed": 10},
    ),
    "resets-corridor-a10": Record("resets", "corridor", None, {"seeds": [5, 6, 7]}),
    "resets-corridor-drop": Record("resets", "corridor", DROP, {"seeds": [5, 6, 7]}),
    "episodes-corridor-steady": Record(
        "episodes", "corridor", DROP, {"seeds": [1_000_018 + i for i in range(6)], "action": [0.0, 0.0]}
    ),
    # IDM+MOBIL's drives, which the reward audit prices (tests/highway/test_reward.py)
    "drives-highway-fast-idm": Record("drives", "highway-fast", None, {"seeds": [1_000_000 + i for i in range(20)]}),
    "drives-corridor-idm": Record("drives", "corridor", None, {"seeds": [1_000_000 + i for i in range(8)]}),
    # the fast path (tests/highway/test_fast.py)
    "paths-highway-fast": Record("paths", "highway-fast", {}, {"seeds": 2, "steps": 120}),
    "paths-highway": Record("paths", "highway", {"vehicles_count": 30}, {"seeds": 2, "steps": 120}),
    "paths-corridor-drop": Record("paths", "corridor", DROP, {"seeds": 2, "steps": 120}),
    "paths-corridor-a10": Record("paths", "corridor", {}, {"seeds": 2, "steps": 120}),
    "paths-merge": Record("paths", "merge", {}, {"seeds": 2, "steps": 120}),
}
"""Every golden file by name (``tests/data/highway/NAME.npz``)."""


Steady = ConstantAction
"""A policy that holds one action (acceleration, steering), on one observation or a batch of them."""


def highway_state(env) -> dict:
    """Every vehicle's state on a straight highway, as the simulator keeps it (lanes by their index)."""
    vehicles = env.unwrapped.road.vehicles
    return {
        "position": np.array([v.position for v in vehicles]),
        "speed": np.array([v.speed for v in vehicles]),
        "heading": np.array([v.heading for v in vehicles]),
        "lane": np.array([v.lane_index[2] for v in vehicles]),
        "target_lane": np.array([getattr(v, "target_lane_index", v.lane_index)[2] for v in vehicles]),
        "target_speed": np.array([getattr(v, "target_speed", 0.0) for v in vehicles]),
        "timer": np.array([getattr(v, "timer", 0.0) for v in vehicles]),
        "delta": np.array([getattr(v, "DELTA", 0.0) if hasattr(v, "timer") else 0.0 for v in vehicles]),
        "ego": vehicles.index(env.unwrapped.vehicle),
    }


def corridor_state(env) -> dict:
    """Every vehicle's state on the corridor (lanes as highway-env's lane indices) and the road objects."""
    vehicles = env.unwrapped.road.vehicles
    return {
        "position": np.array([v.position for v in vehicles]),
        "speed": np.array([v.speed for v in vehicles]),
        "heading": np.array([v.heading for v in vehicles]),
        "lane": [v.lane_index for v in vehicles],
        "target_lane": [getattr(v, "target_lane_index", v.lane_index) for v in vehicles],
        "target_speed": np.array([getattr(v, "target_speed", 0.0) for v in vehicles]),
        "timer": np.array([getattr(v, "timer", 0.0) for v in vehicles]),
        "delta": np.array([v.DELTA if hasattr(v, "timer") else 0.0 for v in vehicles]),
        "min_speed": np.array([v.MIN_SPEED for v in vehicles[1:]]),  # the ego's: the action's, set at each act
        "objects": np.array([o.position for o in env.unwrapped.road.objects]).reshape(-1, 2),
    }


def distribution_state(env) -> dict:
    """What the distribution of initial states is compared on: each vehicle's x, speed and lane, the ego's index."""
    vehicles = env.unwrapped.road.vehicles
    return {
        "x": np.array([v.position[0] for v in vehicles]),
        "speed": np.array([v.speed for v in vehicles]),
        "lane": np.array([v.lane_index[2] for v in vehicles]),
        "ego": vehicles.index(env.unwrapped.vehicle),
    }


def replay_overrides(scenario: str, overrides: dict | None) -> dict | None:
    """``overrides`` as the batched side runs them: on the corridor the route's segments in place of the route."""
    from navtactic.highway.scenarios import resolved_config
    from navtactic.highway.scenarios import scenario as find

    if find(scenario).name != "corridor":
        return overrides
    segments = resolved_config(scenario, overrides)["corridor"]
    return {**{k: v for k, v in (overrides or {}).items() if k != "route"}, "corridor": segments}


def idm_drive(env, seed: int) -> dict:
    """One episode of IDM+MOBIL: each step's forward speed and its lane's speed limit, and its end."""
    from navtactic.registry import learner

    driver = learner("highway", "idm").make()
    obs, info = env.reset(seed=seed)
    driver.reset(env)
    speeds, limits, done = [], [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(driver.act(obs))
        speeds.append(info["forward_speed"])
        limits.append(float(env.unwrapped.vehicle.lane.speed_limit))
        done = terminated or truncated
    return {
        "forward_speed": np.array(speeds),
        "speed_limit": np.array(limits),
        "collision": bool(env.unwrapped.vehicle.crashed),
        "offroad": bool(info["offroad"]),
    }


def record(name: str) -> dict:
    """Record ``name`` live from stock highway-env: ``overrides`` (the batched side's, see
    :func:`replay_overrides`) and what the record's kind holds."""
    import warnings

    from navtactic.highway import bench
    from navtactic.highway.evaluation import run_episode
    from navtactic.highway.scenarios import make_env

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    r = RECORDS[name]
    out: dict = {"overrides": replay_overrides(r.scenario, r.overrides)}
    a = r.args
    if r.kind == "trajectory":
        out["trajectory"] = bench.stock_trajectory(
            r.scenario, a["episodes"], a["steps"], a.get("actions", "idm"), r.overrides, a.get("first_seed", 0)
        )
    elif r.kind == "paths":
        out["paths"] = bench.path_record(r.scenario, a["seeds"], a["steps"], r.overrides)
    elif r.kind in ("resets", "distribution"):
        env = make_env(r.scenario, r.overrides)
        state = corridor_state if r.scenario == "corridor" else highway_state
        state = distribution_state if r.kind == "distribution" else state
        out["states"] = []
        for seed in a["seeds"]:
            env.reset(seed=seed)
            out["states"].append(state(env))
        if r.kind == "resets":
            env.reset()
            out["next"] = state(env)
        env.close()
    elif r.kind == "episodes":
        env = make_env(r.scenario, r.overrides)
        out["rows"] = [run_episode(env, Steady(a["action"]), seed).to_dict() for seed in a["seeds"]]
        env.close()
    elif r.kind == "drives":
        env = make_env(r.scenario, r.overrides)
        out["drives"] = [idm_drive(env, seed) for seed in a["seeds"]]
        env.close()
    else:
        raise ValueError(f"unknown record kind {r.kind!r}")
    return out


def compare_trajectory(name: str) -> dict:
    """The batched simulator on a ``trajectory`` record's seeds and actions against what stock highway-env
    did: :func:`navtactic.highway.bench.compare_batched`'s figures."""
    from navtactic.highway.bench import compare_trajectory as compare

    data = load(name)
    return compare(RECORDS[name].scenario, data["trajectory"], data["overrides"])


def compare_paths(name: str) -> dict:
    """The fast path on a ``paths`` record's episodes against what highway-env's own code did:
    :func:`navtactic.highway.bench.compare_paths`'s steps and differences."""
    from navtactic.highway.bench import compare_path_record

    r, data = RECORDS[name], load(name)
    return compare_path_record(r.scenario, data["paths"], r.args["seeds"], r.args["steps"], data["overrides"])


def _has_array(value) -> bool:
    if isinstance(value, np.ndarray):
        return True
    if isinstance(value, dict):
        return any(_has_array(v) for v in value.values())
    return isinstance(value, list) and any(_has_array(v) for v in value)


def _flatten(value, prefix: str, arrays: dict, plain: dict) -> None:
    """The arrays of a record into ``arrays`` and the rest (JSON) into ``plain``, under their paths
    (``states.0.position``)."""
    if isinstance(value, np.ndarray):
        arrays[prefix] = value
    elif isinstance(value, dict) and _has_array(value):
        for key, item in value.items():
            _flatten(item, f"{prefix}.{key}", arrays, plain)
    elif isinstance(value, list) and _has_array(value):
        for i, item in enumerate(value):
            _flatten(item, f"{prefix}.{i}", arrays, plain)
    else:
        plain[prefix] = value


def save(name: str, data: dict) -> Path:
    """Write a :func:`record` as ``tests/data/highway/NAME.npz`` (compressed, atomically)."""
    arrays: dict = {}
    plain: dict = {}
    for key, value in data.items():
        _flatten(value, key, arrays, plain)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, __json__=np.array(json.dumps(plain, sort_keys=True)), **arrays)
    DATA.mkdir(parents=True, exist_ok=True)
    path = DATA / f"{name}.npz"
    tmp = path.with_suffix(".npz.tmp")
    tmp.write_bytes(buffer.getvalue())
    tmp.replace(path)
    return path


def load(name: str) -> dict:
    """A golden file as :func:`record` gave it (lane indices as tuples again)."""
    path = DATA / f"{name}.npz"
    with np.load(path, allow_pickle=False) as data:
        flat = {key: data[key] for key in data.files if key != "__json__"}
        plain = json.loads(str(data["__json__"]))
    out: dict = {}
    for key, value in [*flat.items(), *plain.items()]:
        parts = key.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(int(part) if part.isdigit() else part, {})
        if parts[-1] in ("lane", "target_lane") and isinstance(value, list):
            value = [tuple(v) for v in value]
        node[parts[-1]] = value
    return _lists(out)


def _lists(node):
    """Dicts keyed 0..n-1 back into lists."""
    if not isinstance(node, dict):
        return node
    node = {k: _lists(v) for k, v in node.items()}
    if node and all(isinstance(k, int) for k in node):
        return [node[i] for i in range(len(node))]
    return node


def same(a, b) -> bool:
    """Whether two records are equal, array for array and bit for bit (NaN equal to NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype.kind in "fc" and b.dtype.kind in "fc":
            return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
        return a.shape == b.shape and np.array_equal(a, b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def main(argv: list[str]) -> int:
    names = argv or list(RECORDS)
    unknown = [n for n in names if n not in RECORDS]
    if unknown:
        print(f"unknown record(s) {', '.join(unknown)}; choose from {', '.join(RECORDS)}", file=sys.stderr)
        return 2
    for name in names:
        path = save(name, record(name))
        print(f"{path.relative_to(DATA.parents[1])}: {path.stat().st_size / 1024:.0f} KiB")
    total = sum(p.stat().st_size for p in DATA.glob("*.npz"))
    print(f"{len(list(DATA.glob('*.npz')))} files, {total / 1024:.0f} KiB in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))


__all__ = [
    "DATA",
    "RECORDS",
    "Record",
    "Steady",
    "compare_paths",
    "compare_trajectory",
    "load",
    "record",
    "replay_overrides",
    "same",
    "save",
]
