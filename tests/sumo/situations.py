"""Staged SUMO drives for the tests, in a process of their own (libsumo holds one simulation at a time, and the
tests' own process stays free of it): ``python -m tests.sumo.situations NAME ...`` drives each in turn and prints
one JSON line, each drive's figures and what SUMO's state was at each step by its name.

- ``slow-ahead-constant`` / ``slow-ahead-idm``: on corridor-drop (ab, bc, cd), the ego starts in the right lane of
  ab at 25 m/s, a car at 5 m/s drives 150 m ahead of it in the same lane and keeps it; the constant-speed
  policy (keeps its lane at 25 m/s, never looks at traffic) drives into it, IDM+MOBIL brakes or overtakes.
- ``lane-ends-lane`` / ``lane-ends-idm``: the ego starts in the left lane of ab, which becomes bc's left lane
  and ends at C; lane keeping drives to its end, IDM+MOBIL merges right before it.
- ``close-behind``: a car stands 100 m ahead of the ego in its lane; a scripted policy brakes to stand 1 m behind
  it (closer than SUMO's minGap of 2.5 m, without touching it): no collision, as in highway-env.
- ``lights-idm``: IDM+MOBIL alone on the DRT route's first 1.2 km (to 143308552#1): it stands at the red lights (a
  standing vehicle at each stop line in its corridor), runs none and arrives; the time it waited does not count
  against the corridor's time limit.
- ``round-trip``: IDM+MOBIL on the DRT route's first 850 m (nine edges to 143308542#8: curves, junctions, 12 cars
  along): where the frame put the ego in SUMO and where SUMO says it is, and the frame's corridor position of that
  SUMO state against the corridor's own.
"""

from __future__ import annotations

import json
import math
import sys

from navtactic.highway.drivers import ConstantSpeed
from navtactic.registry import learner
from navtactic.sumo.drive import EGO, drive
from navtactic.sumo.tactical import TacticalEgo


class Watch:
    """Records the ego's SUMO lane and position, its leader and the slow car's state after every step."""

    def __init__(self, slow: bool, ahead: float = 150.0, speed: float = 5.0) -> None:
        self.slow, self.ahead, self.speed, self.rows = slow, ahead, speed, []

    def setup(self, ls) -> None:
        if not self.slow:
            return
        lane = ls.vehicle.getLaneID(EGO)
        ls.route.add("slow_route", ["ab", "bc", "cd"])
        ls.vehicle.add(
            "slow",
            "slow_route",
            depart="now",
            departLane=lane.rsplit("_", 1)[1],
            departPos=f"{ls.vehicle.getLanePosition(EGO) + self.ahead:.2f}",
            departSpeed=f"{self.speed:g}",
        )
        if self.speed > 0:
            ls.vehicle.setMaxSpeed("slow", self.speed)
        else:
            ls.vehicle.setSpeed("slow", 0.0)
        ls.vehicle.setLaneChangeMode("slow", 0)

    def step(self, ls) -> None:
        if EGO not in ls.vehicle.getIDList():
            return
        row = {
            "lane": ls.vehicle.getLaneID(EGO),
            "pos": ls.vehicle.getLanePosition(EGO),
            "speed": ls.vehicle.getSpeed(EGO),
            "xy": ls.vehicle.getPosition(EGO),
        }
        if "slow" in ls.vehicle.getIDList():
            row["slow_lane"], row["slow_pos"] = ls.vehicle.getLaneID("slow"), ls.vehicle.getLanePosition("slow")
        self.rows.append(row)


class RoundTrip(Watch):
    """Also maps SUMO's ego back into the corridor after every step."""

    def __init__(self, ego: TacticalEgo) -> None:
        super().__init__(False)
        self.ego = ego

    def step(self, ls) -> None:
        super().step(ls)
        if not self.rows or not self.ego.tally.trace:
            return
        x, y, heading, px, py = self.ego.tally.trace[-1]
        car = self.ego.core.vehicle
        back = self.ego.frame.to_corridor(
            ls.vehicle.getLaneID(EGO),
            ls.vehicle.getLanePosition(EGO),
            ls.vehicle.getLateralLanePosition(EGO),
            ls.vehicle.getAngle(EGO),
        )
        sx, sy = ls.vehicle.getPosition(EGO)
        front = (x + 0.5 * car.LENGTH * math.cos(heading), y + 0.5 * car.LENGTH * math.sin(heading))
        self.rows[-1].update(placed=math.hypot(sx - px, sy - py), back=back, front=front, heading=heading)


class StopBehind(ConstantSpeed):
    """Keeps its lane at 15 m/s and brakes (evenly, from when it needs 2.5 m/s²) to stand ``gap`` metres behind the
    car ahead in the corridor the drive builds (``ego``, set once the drive made it)."""

    def __init__(self, gap: float) -> None:
        super().__init__(15.0)
        self.gap, self.ego = gap, None

    def act(self, obs):
        action = super().act(obs)
        car = self.ego.core.vehicle
        ahead = [
            v.position[0] - car.position[0] - (v.LENGTH + car.LENGTH) / 2
            for v in self.ego.core.road.vehicles[1:]
            if v.position[0] > car.position[0] and abs(v.position[1] - car.position[1]) < 2
        ]
        if ahead:
            room = min(ahead) - self.gap
            needed = car.speed**2 / (2 * room) if room > 0.05 else 5.0
            if needed >= 2.5 or room <= 0.05:
                action[0] = -min(needed, 5.0) / 5.0  # the action's acceleration range is ±5 m/s²
        return action


def staged(name: str) -> dict:
    if name == "close-behind":
        stop = StopBehind(1.0)
        ego = TacticalEgo(stop, {}, seed=0, name="stop", start_lane=2)
        stop.ego = ego
        watch = Watch(True, ahead=100.0, speed=0.0)
        result = drive("corridor-drop", "ab", "cd", controller=ego, situation=watch)
        return {"result": result.to_dict(), "rows": watch.rows}
    if name == "lights-idm":
        ego = TacticalEgo(learner("highway", "idm").make(), {}, seed=3, name="idm")
        result = drive("DRT", "143308562#2", "143308552#1", controller=ego, seed=3)  # alone: it meets the lights
        return {"result": result.to_dict(), "rows": [], "duration": ego.duration}
    if name == "round-trip":
        ego = TacticalEgo(learner("highway", "idm").make(), {}, seed=3, name="idm")
        watch: Watch = RoundTrip(ego)
        result = drive("DRT", "143308562#2", "143308542#8", controller=ego, situation=watch, along=12, seed=3)
    else:
        base = name.rsplit("-", 1)[1]
        policy = ConstantSpeed(25.0) if base == "constant" else learner("highway", base).make()
        lane = 2 if name.startswith("slow-ahead") else 0
        ego = TacticalEgo(policy, {}, seed=0, name=base, start_lane=lane)
        watch = Watch(name.startswith("slow-ahead"))
        result = drive("corridor-drop", "ab", "cd", controller=ego, situation=watch)
    return {"result": result.to_dict(), "rows": watch.rows}


if __name__ == "__main__":
    print(json.dumps({name: staged(name) for name in sys.argv[1:]}))
