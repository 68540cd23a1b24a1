"""Traffic lights: the light states (SUMO's letters), the yellow rule's braking, and the lights along a route as
the corridor runs them (each light's program from the network file).

One home for what three places share: the corridor (:mod:`navtactic.highway.corridor`, its signal plans laid by
:mod:`navtactic.highway.scenarios`), the batched simulator (:mod:`navtactic.highway.sim`) and the SUMO drive's
stop line (:mod:`navtactic.sumo.tactical`) read the same states and the same rule. A core module: it imports
nothing of navtactic but its errors, so every level may use it.

A route edge whose junction at its end is a traffic light gets a signal plan: the program's phase durations, its
offset, and for each corridor lane of the edge that goes on along the route the state its connection shows in
each phase (SUMO's letters: ``G``/``g`` go, ``y``/``Y`` yellow, ``r``/``R``/``u`` stop, ``s``/``o``/``O`` as
go). A lane that does not go on has no signal: it ends at an obstacle anyway. SUMO runs a program from its
offset: at time ``t`` it is ``(t - offset) mod cycle`` into its cycle.

An actuated program (the OSM networks' lights) is run as SUMO runs it when no car waits across the route: SUMO
ends an actuated phase at its minimum duration when its detectors see no car, so a phase that lets none of the
route's lanes go lasts its ``minDur``; every other phase (the route's green, yellow, all red) its own duration.
The corridor does not model the detectors themselves.
"""

from __future__ import annotations

import functools
from pathlib import Path

from navtactic.errors import NavtacticError

GO = ("G", "g", "s", "o", "O")
"""The states that let a car go."""
STOP = ("r", "R", "u")
"""The states that tell a car to stand at the stop line: red, and red-yellow (green is coming)."""
YELLOW = ("y", "Y")
"""The states that tell a car to stop if it can: where it would brake no harder than :data:`YELLOW_BRAKE`."""
YELLOW_BRAKE = 4.5
"""[m/s²] The hardest braking a yellow light asks for (SUMO's default decel of a passenger car); a car that
would need more drives on, in the corridor and in the SUMO drive."""


def signal_plans(net_file: str | Path, segments: list[dict], order: list[list[int]]) -> list[dict | None]:
    """Each segment's signal plan (None: no light at its end), ``segments`` the corridor's rows of the route
    on ``net_file`` and ``order[k]`` segment k's SUMO lane of each corridor lane."""
    net = _net(str(net_file))
    plans: list[dict | None] = []
    for k, seg in enumerate(segments):
        if k + 1 == len(segments):
            plans.append(None)
            continue
        edge, after = net.getEdge(seg["edge"]), net.getEdge(segments[k + 1]["edge"])
        links: dict[int, tuple[str, int]] = {}
        for conn in edge.getOutgoing().get(after, []):
            tls, link = conn.getTLSID(), conn.getTLLinkIndex()
            sumo_lane = conn.getFromLane().getIndex()
            if tls and link >= 0 and sumo_lane in order[k]:
                lane = order[k].index(sumo_lane)
                if str(lane) in seg["continues"] or lane in seg["continues"]:
                    links.setdefault(lane, (tls, link))
        if not links:
            plans.append(None)
            continue
        tls = {t for t, _ in links.values()}
        if len(tls) != 1:
            raise NavtacticError(f"route edge {seg['edge']} ends at {len(tls)} traffic lights, not one.")
        (tls_id,) = tls
        programs = net.getTLS(tls_id).getPrograms()
        program = programs.get("0") or next(iter(programs.values()))
        phases = program.getPhases()
        actuated = program._type == "actuated"
        plans.append(
            {
                "tls": tls_id,
                "offset": float(program._offset),
                "durations": [
                    float(p.minDur)
                    if actuated and p.minDur > 0 and not any(p.state[link] in GO for _, link in links.values())
                    else float(p.duration)
                    for p in phases
                ],
                "lanes": {
                    str(lane): "".join(p.state[link] for p in phases) for lane, (_, link) in sorted(links.items())
                },
            }
        )
    return plans


def worst_wait(plan: dict) -> float:
    """[s] The longest a lane of ``plan`` may be told to stop or slow in one cycle (its phases other than go)."""
    durations = plan["durations"]
    return max(
        sum(d for d, s in zip(durations, states, strict=True) if s in STOP + YELLOW)
        for states in plan["lanes"].values()
    )


@functools.lru_cache(maxsize=4)
def _net(path: str):
    import sumolib

    try:
        return sumolib.net.readNet(path, withPrograms=True)
    except Exception as exc:  # sumolib raises what its XML parser raises
        raise NavtacticError(f"the network {path} cannot be read for its traffic lights ({exc}).") from None


__all__ = ["GO", "STOP", "YELLOW", "YELLOW_BRAKE", "signal_plans", "worst_wait"]
