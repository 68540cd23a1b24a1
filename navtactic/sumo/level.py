"""The ``sumo`` level of the batch runner: highway policies driven inside SUMO along a route, one drive an episode.

A ``sumo`` experiment names a route as a ``corridor`` experiment does (``env``: net, from, to, highway-env
settings, the simulator learners train on): its learners train on that route's corridor, exactly as in a
corridor experiment (the same training inputs, so ``--reuse`` finds a corridor experiment's policies), and
every policy is evaluated by drives in SUMO (:func:`navtactic.sumo.drive.drive` with a
:class:`~navtactic.sumo.tactical.TacticalEgo`). A policy trained in another experiment is driven with
``trained_in``. The evaluation settings add SUMO's traffic: ``along`` cars placed around the ego on the route as
the corridor places its traffic, and ``traffic`` background trips across the network. Episode ``i`` is a drive
with seed ``episode_seeds(episodes, seed)[i]`` (SUMO's seed, the traffic's and the corridor start's), the same
for every policy. The drives of a cell run one after the other in its worker process (libsumo holds one
simulation at a time); cells run side by side in their own processes.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from navtactic.highway.level import HIGHWAY, CorridorLevel, EvalHighway
from navtactic.level import Learner, flag, number


class EvalSumo(EvalHighway):
    along: Annotated[int, Field(ge=0)] = 15
    """Cars placed around the ego's start on the route, as the corridor places its 15 (4 of them behind)."""
    traffic: Annotated[int, Field(ge=0)] = 0
    """Background trips across the whole network (SUMO's randomTrips.py)."""


def drive_row(result) -> dict:
    """One evaluation row of a drive (:class:`~navtactic.sumo.drive.DriveResult` with a tactical controller)."""
    f = result.tactical
    return {
        "route_completed": bool(result.arrived),
        "collision": bool(f["collision"]),
        "offroad": bool(f["offroad"]),
        "missed_lane": bool(f["missed_lane"]),
        "teleported": f["end"] == "teleport",
        "end": f["end"],
        "mean_speed": f["mean_speed"],
        "travel_time": None if not result.arrived else float(result.travel_time),
        "route_progress": f["route_progress"],
        "distance_m": float(result.distance),
        "lane_changes": f["lane_changes"],
        "lane_change_share": f["lane_change_share"],
        "overtakes": f["overtakes"],
        "mean_headway_s": f["mean_headway_s"],
        "hard_brakes": f["hard_brakes"],
        "imposed_hard_brakes": f["imposed_hard_brakes"],
        "near_misses": f["near_misses"],
        "red_lights": f["red_lights"],
        "teleports": int(result.teleports),
    }


class SumoLevel(CorridorLevel):
    name = "sumo"
    about = "highway policies driven inside SUMO along a route's real geometry, among SUMO's traffic"
    eval_model = EvalSumo
    metrics = [
        ("route_completion_rate", "route completion", flag("route_completed"), True),
        ("collision_rate", "collision rate", flag("collision"), True),
        ("offroad_rate", "off-road rate", flag("offroad"), True),
        ("missed_lane_rate", "missed its lane", flag("missed_lane"), True),
        ("mean_speed", "mean speed [m/s]", number("mean_speed"), False),
        ("travel_time_s", "travel time [s]", number("travel_time", only="route_completed"), False),
        ("lane_changes", "lane changes", number("lane_changes"), False),
        ("lane_change_share", "changing lanes", number("lane_change_share"), True),
        ("overtakes", "overtakes", number("overtakes"), False),
        ("mean_headway_s", "time headway [s]", number("mean_headway_s"), False),
        ("hard_brakes", "hard brakes", number("hard_brakes"), False),
        ("near_misses", "near misses", number("near_misses"), False),
        ("red_lights", "red lights run", number("red_lights"), False),
    ]

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        from navtactic.highway.evaluation import episode_seeds, interface, policy_task
        from navtactic.sumo.drive import drive
        from navtactic.sumo.tactical import TacticalEgo

        make = None
        if policy is None:
            make = learner.make  # a highway baseline: a driver made afresh for each drive
            assert make is not None
            route, keys = evaluation["baseline"]["overrides"]["route"], {}
        else:
            assert sidecar is not None  # a trained policy comes with its sidecar
            keys = interface(policy_task(sidecar, None)[1])
            there = evaluation.get("env") or train
            assert there is not None  # trained here (train) or elsewhere (the evaluation's env)
            route = there["overrides"]["route"]
        rows = []
        for i, s in enumerate(episode_seeds(evaluation["episodes"], evaluation["seed"])):
            ego = TacticalEgo(policy if make is None else make(), keys, s, learner.name)
            result = drive(
                route["net"],
                route["from"],
                route["to"],
                traffic=evaluation["traffic"],
                along=evaluation["along"],
                seed=s,
                controller=ego,
            )
            rows.append({"episode": i, "seed": s, **drive_row(result)})
        return rows


SUMO = SumoLevel(HIGHWAY.table)
LEVELS = (SUMO,)
