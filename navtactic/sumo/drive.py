"""A libsumo drive: the ego car follows the navigation level's A* route (:mod:`navtactic.nav.router`) through real
SUMO traffic and re-plans around closures.

Who drives the ego is the drive's ``controller``: none, and SUMO's own models drive it (Krauss and LC2013); a
:class:`Controller` (:class:`navtactic.sumo.tactical.TacticalEgo`: a trained policy or a highway baseline), and
that controller drives it at its decision rate, SUMO's step being one decision. Around the ego the drive starts
SUMO's traffic (:func:`random_trips` across the network, :func:`route_traffic` along the route) and, given a
folder, writes what the drive did (:func:`export`).

libsumo holds one simulation at a time in a process: drives in one process run one after the other (each
starts SUMO afresh and closes it, so a drive is the same whatever ran before it in the process); drives side
by side need processes of their own.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, cast

from navtactic.errors import NavtacticError
from navtactic.nav.graph import RoadGraph, load_graph
from navtactic.nav.networks import resolve_network, sumo_home
from navtactic.nav.reference import PARITY_OPTIONS
from navtactic.nav.router import Closures, Router
from navtactic.seeding import check_seed

if TYPE_CHECKING:
    from navtactic.sumo.tactical import Tally

EGO = "ego"
_RUNNING = False


@dataclass
class ClosureEvent:
    """Close ``edge`` (all lanes, for the ego's class) at simulation time ``time`` (s)."""

    time: float
    edge: str

    @classmethod
    def parse(cls, text: str) -> ClosureEvent:
        t, sep, edge = text.partition(":")
        try:
            when = float(t)
        except ValueError:
            when = -1.0
        if not sep or not edge or when < 0:
            raise NavtacticError(f"--close-at takes TIME:EDGE with a time >= 0 in seconds, not {text!r}.")
        return cls(when, edge)


@dataclass
class DriveResult:
    arrived: bool
    travel_time: float
    distance: float
    replans: int
    edges: list[str]
    routes: list[list[str]] = field(default_factory=list)
    closed: list[str] = field(default_factory=list)
    background: int = 0
    driver: str = "sumo"
    """Who drove the ego: ``sumo`` (SUMO's own models) or the tactical controller's name."""
    tactical: dict | None = None
    """The tactical controller's figures (:meth:`navtactic.sumo.tactical.Tally.figures`), None for ``sumo``."""
    teleports: int = 0
    """Teleports of any vehicle while the ego drove (the ego's own ends the drive as a failure)."""

    def to_dict(self) -> dict:
        return asdict(self)


class Controller(Protocol):
    """Who drives the SUMO ego instead of SUMO's own models (a drive without one leaves the ego to Krauss and
    LC2013): :class:`navtactic.sumo.tactical.TacticalEgo` is one. The drive places the ego where :meth:`start`
    says, hands it over with :meth:`attach` once SUMO has inserted it, then calls :meth:`decide` before every SUMO
    step (one decision a step) until it returns why the drive ends, :meth:`collided` after every step, and
    :meth:`replan` when a closure changes the route; ``ls`` is the ``libsumo`` module, ``graph`` the route's
    :class:`~navtactic.nav.graph.RoadGraph`."""

    name: str
    """Who drives, as the drive's result records it (:attr:`DriveResult.driver`)."""
    period: float
    """[s] One decision: the SUMO step length of the drive."""
    duration: float
    """[s] The time limit of its episode on the current route (known after :meth:`start` and :meth:`replan`)."""
    waiting: bool
    """Whether a red light held the ego at the last decision (the time limit does not count that decision)."""
    tally: Tally
    """What the drive did, decision by decision: the result's figures and the pictures are drawn from it."""

    def start(self, ls, graph: RoadGraph, edges: list[str]) -> tuple[int, float, float]:
        """Get ready to drive route ``edges``; the ego's SUMO lane index, front position on the first edge [m]
        and speed [m/s] to depart with."""
        ...

    def attach(self, ls) -> None:
        """Take over the ego SUMO has just inserted."""
        ...

    def decide(self, ls) -> str:
        """Observe, act and move the ego for the coming step; why the drive ends ('' while it goes on)."""
        ...

    def collided(self, ls) -> bool:
        """Whether SUMO's last step saw the ego collide."""
        ...

    def end(self, why: str) -> str:
        """End the drive for ``why`` (a reason the drive saw, such as ``collision``); returns it."""
        ...

    def replan(self, ls, graph: RoadGraph, edges: list[str]) -> None:
        """Drive on along the new route ``edges`` (its first edge the one the ego is on, or the one it just left)."""
        ...


class Situation(Protocol):
    """What stages and watches a drive under a controller (the tests' staged drives): :meth:`setup` once the ego
    is in SUMO (add cars, set their speeds), :meth:`step` after every SUMO step."""

    def setup(self, ls) -> None: ...

    def step(self, ls) -> None: ...


def random_trips(net: Path, out: Path, count: int, seed: int, end: float = 300.0) -> Path:
    """``count`` background trips from SUMO's randomTrips.py (seeded), departing in [0, end)."""
    tool = sumo_home() / "tools" / "randomTrips.py"
    cmd = [
        sys.executable,
        str(tool),
        "-n",
        str(net),
        "-o",
        str(out),
        "--seed",
        str(seed),
        "-b",
        "0",
        "-e",
        str(end),
        "-p",
        f"{end / count:.6f}",
        "--validate",
        "--prefix",
        "bg",
        "--min-distance",
        "200",
    ]
    env = {**os.environ, "SUMO_HOME": str(sumo_home())}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=out.parent)
    if proc.returncode != 0 or not out.exists():
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise NavtacticError(f"randomTrips.py failed: {tail}")
    return out


ROUTE_TRAFFIC_BEHIND = 0.25
"""Share of the route traffic placed behind the ego's start (the corridor's 4 of 15)."""


def route_traffic(libsumo, graph, planned: list[str], count: int, seed: int, ego_at: float) -> int:
    """``count`` cars on the first edge of the route, as the corridor places its traffic around the ego's start
    ``ego_at`` [m]: a quarter behind, the rest ahead, each (12 + v) m · exp(-5/40 · lanes) · U(0.9, 1.1) after the
    last, at v ~ U(0.7, 0.8) of the speed limit, in a random lane the class may use; they follow the route with
    SUMO's models. Returns how many fit on the edge (the rest are not placed)."""
    import numpy as np

    from navtactic.nav.corridor import usable_lanes

    rng = np.random.default_rng([seed, 1])
    first = graph.edge(planned[0], "route edge")
    lanes, length, limit = usable_lanes(graph, first), float(graph.length[first]), float(graph.speed[first])
    speeds = rng.uniform(0.7, 0.8, count) * limit

    def gap(v: float) -> float:
        return (12 + v) * float(np.exp(-5 / 40 * len(lanes))) * float(rng.uniform(0.9, 1.1))

    behind = int(round(count * ROUTE_TRAFFIC_BEHIND))
    positions, at = [], ego_at
    for v in speeds[:behind]:
        at -= gap(v)
        positions.append(at)
    at = ego_at
    for v in speeds[behind:]:
        at += gap(v)
        positions.append(at)
    libsumo.route.add("traffic_route", planned)
    placed = 0
    for n, (pos, v) in enumerate(zip(positions, speeds, strict=True)):
        if not 5.0 <= pos <= length - 5.0:
            continue
        lane = int(lanes[int(rng.integers(len(lanes)))])
        libsumo.vehicle.add(
            f"rt{n}",
            "traffic_route",
            depart="now",
            departLane=str(lane),
            departPos=f"{pos:.3f}",
            departSpeed=f"{v:.3f}",
        )
        placed += 1
    return placed


def drive(
    spec: str,
    from_edge: str,
    to_edge: str,
    close_at: list[ClosureEvent] | None = None,
    traffic: int = 0,
    seed: int = 0,
    max_time: float = 3600.0,
    out_dir: Path | None = None,
    controller: Controller | None = None,
    along: int = 0,
    situation: Situation | None = None,
) -> DriveResult:
    """Drive the ego car from ``from_edge`` to ``to_edge`` in SUMO, closing edges at the given times: SUMO's own
    models drive it, or the ``controller`` does (:class:`Controller`, such as
    :class:`~navtactic.sumo.tactical.TacticalEgo`). ``traffic`` background trips cross the whole network
    (:func:`random_trips`); ``along`` cars start around the ego on the route and follow it
    (:func:`route_traffic`). A ``situation`` (with a controller) stages and watches a drive (:class:`Situation`).
    With ``out_dir`` the drive's routes and pictures are written there (:func:`export`)."""
    check_seed(seed, "seed")
    global _RUNNING
    if _RUNNING:
        raise NavtacticError("libsumo holds one simulation at a time; start a new process for a drive beside it.")
    for name, value in (("--traffic", traffic), ("--along", along)):
        if value < 0:
            raise NavtacticError(f"{name} must not be negative, not {value}.")
    path = resolve_network(spec)
    graph = load_graph(path)
    router = Router(graph, "time")
    events = sorted(close_at or [], key=lambda e: e.time)
    closures = Closures()
    for ev in events:
        graph.edge(ev.edge, "closed edge")
    planned = router.route(from_edge, to_edge).edges
    import libsumo

    _RUNNING = True
    try:
        with tempfile.TemporaryDirectory(prefix="navtactic-drive-") as tmp:
            args = [
                "sumo",
                "-n",
                str(path),
                "--seed",
                str(seed),
                "--no-step-log",
                "true",
                "--no-warnings",
                "true",
                "--ignore-route-errors",
                "true",
                "--time-to-teleport",
                "120",
                "--begin",
                "0",
                *PARITY_OPTIONS,
            ]
            if controller is not None:
                args += ["--step-length", f"{controller.period:g}", "--collision.action", "warn"]
                # a collision is contact, as highway-env's box overlap (SUMO's default registers one whenever a gap
                # falls below the follower's minGap, 2.5 m, which its own models keep and a policy need not)
                args += ["--collision.check-junctions", "true", "--collision.mingap-factor", "0"]
            if traffic > 0:
                args += ["-r", str(random_trips(path, Path(tmp) / "trips.xml", traffic, seed))]
            tripinfo = Path(tmp) / "tripinfo.xml"
            libsumo.start([*args, "--tripinfo-output", str(tripinfo)])
            try:
                if controller is None:
                    if along:
                        route_traffic(libsumo, graph, planned, along, seed, 10.0)
                    result = _run_sumo(libsumo, router, closures, planned, to_edge, events, max_time)
                else:
                    result = _run_controller(
                        libsumo,
                        controller,
                        router,
                        closures,
                        planned,
                        to_edge,
                        events,
                        max_time,
                        along,
                        seed,
                        situation,
                    )
            finally:
                libsumo.close()
            if result.arrived and controller is None:
                result.travel_time, result.distance = _ego_trip(tripinfo)
    finally:
        _RUNNING = False
    result.background = traffic
    if out_dir is not None:
        export(graph, result, out_dir, controller)
    return result


def _run_sumo(
    libsumo,
    router: Router,
    closures: Closures,
    planned: list[str],
    target: str,
    events: list[ClosureEvent],
    max_time: float,
) -> DriveResult:
    """The drive with the ego under SUMO's own models: inserted at the start of the route as soon as it fits,
    driven until it arrives or ``max_time``, re-planned around closures (:func:`_close`)."""
    sim, veh = libsumo.simulation, libsumo.vehicle
    libsumo.route.add("ego_route", planned)
    veh.add(EGO, "ego_route", depart="now", departLane="best", departSpeed="0")
    veh.setColor(EGO, (255, 0, 0, 255))
    routes = [planned]
    driven: list[str] = []
    depart = None
    distance = 0.0
    replans = 0
    pending = list(events)
    arrived = False
    while sim.getTime() < max_time:
        sim.step()
        now = sim.getTime()
        if EGO in sim.getArrivedIDList():
            arrived = True
            break
        if EGO not in veh.getIDList():
            continue
        if depart is None:
            depart = now - sim.getDeltaT()
        road = veh.getRoadID(EGO)
        if road and not road.startswith(":") and (not driven or driven[-1] != road):
            driven.append(road)
        distance = veh.getDistance(EGO)
        pending, new = _close(libsumo, router, closures, pending, now, target)
        if new is not None:
            routes.append(new)
            replans += 1
    if arrived and (not driven or driven[-1] != target):
        driven.append(target)
    travel = (sim.getTime() - depart) if (arrived and depart is not None) else float("nan")
    return DriveResult(arrived, round(travel, 3), round(distance, 3), replans, driven, routes, sorted(closures.edges))


def _close(
    libsumo, router: Router, closures: Closures, pending: list[ClosureEvent], now: float, target: str
) -> tuple[list[ClosureEvent], list[str] | None]:
    """Close the edges whose time has come (in our router and in SUMO); when one lies ahead on the ego's route,
    re-plan from where the ego is and give SUMO the new route. The closures still to come, and the new route
    (None: no re-plan)."""
    veh = libsumo.vehicle
    due = [ev for ev in pending if ev.time <= now]
    if not due:
        return pending, None
    pending = [ev for ev in pending if ev.time > now]
    for ev in due:
        closures.add(ev.edge, router.graph)
        for lane in range(libsumo.edge.getLaneNumber(ev.edge)):
            libsumo.lane.setDisallowed(f"{ev.edge}_{lane}", ["passenger"])
    route = list(veh.getRoute(EGO))
    idx = veh.getRouteIndex(EGO)
    ahead = set(route[idx + 1 :])
    if not any(ev.edge in ahead for ev in due):
        return pending, None
    # on a junction the car is committed to the next edge: re-plan from there
    on_junction = veh.getRoadID(EGO).startswith(":")
    start = route[idx + 1] if on_junction and idx + 1 < len(route) else route[idx]
    new = router.replan(start, target, closures).edges
    if on_junction and start != route[idx]:
        new = [route[idx], *new]
    veh.setRoute(EGO, new)
    return pending, new


def _run_controller(
    libsumo,
    controller: Controller,
    router: Router,
    closures: Closures,
    planned: list[str],
    target: str,
    events: list[ClosureEvent],
    max_time: float,
    along: int,
    seed: int,
    situation: Situation | None = None,
) -> DriveResult:
    """The drive with the ego under ``controller``: inserted where its corridor episode starts, then one
    decision a step until its episode ends, the corridor's time limit (renewed at a re-plan, and longer by each
    decision a red light held the ego) or ``max_time``;
    closures as for SUMO's own driver, a re-plan handing the controller the new route."""
    graph = router.graph
    sim, veh = libsumo.simulation, libsumo.vehicle
    lane, pos, speed = controller.start(libsumo, graph, planned)
    if along:
        route_traffic(libsumo, graph, planned, along, seed, pos)
    libsumo.route.add("ego_route", planned)
    veh.add(EGO, "ego_route", depart="now", departLane=str(lane), departPos=f"{pos:.3f}", departSpeed=f"{speed:.3f}")
    veh.setColor(EGO, (255, 0, 0, 255))
    while EGO not in veh.getIDList() and sim.getTime() < max_time:
        sim.step()  # SUMO inserts the ego when its place is free
    driven: list[str] = []
    routes, pending = [planned], list(events)
    teleports = 0
    depart = sim.getTime()
    end = ""
    if EGO in veh.getIDList():
        controller.attach(libsumo)
        if situation is not None:
            situation.setup(libsumo)
        limit = min(max_time, depart + controller.duration)
        while sim.getTime() < limit:
            road = veh.getRoadID(EGO)
            if road and not road.startswith(":") and (not driven or driven[-1] != road):
                driven.append(road)
            end = controller.decide(libsumo)
            if end:
                break
            if controller.waiting:  # a red light holds it: the corridor episode's limit never counts that
                limit = min(max_time, limit + controller.period)
            sim.step()
            if situation is not None:
                situation.step(libsumo)
            starting = sim.getStartingTeleportIDList()
            teleports += len(starting)
            if controller.collided(libsumo):
                end = controller.end("collision")
                break
            if EGO in starting or EGO not in veh.getIDList():
                end = controller.end("teleport")
                break
            pending, new = _close(libsumo, router, closures, pending, sim.getTime(), target)
            if new is not None:
                controller.replan(libsumo, graph, new)
                routes.append(new)
                limit = min(max_time, max(limit, sim.getTime() + controller.duration))
        if EGO in veh.getIDList():
            veh.remove(EGO)
    arrived = end == "route completed"
    if arrived and driven[-1:] != [target]:
        driven.append(target)
    figures = controller.tally.figures()
    travel = round(sim.getTime() - depart, 3) if arrived else float("nan")
    return DriveResult(
        arrived,
        travel,
        figures["distance"],
        len(routes) - 1,
        driven,
        routes,
        sorted(closures.edges),
        driver=controller.name,
        tactical=figures,
        teleports=teleports,
    )


def _ego_trip(tripinfo: Path) -> tuple[float, float]:
    """The ego's duration (s) and route length (m) from SUMO's tripinfo output."""
    import xml.etree.ElementTree as ET

    for trip in ET.parse(tripinfo).getroot().iter("tripinfo"):
        if trip.get("id") == EGO:
            # SUMO writes both attributes of every trip
            return float(cast(str, trip.get("duration"))), float(cast(str, trip.get("routeLength")))
    raise NavtacticError("SUMO wrote no trip information for the ego car.")


def export(graph: RoadGraph, result: DriveResult, out_dir: Path, controller: Controller | None = None) -> None:
    """ego.rou.xml, route.png and drive.json; under a tactical controller also drive.png (the ego's path and its
    events over the network) and drive.gif (its surroundings), drawn from what the controller recorded."""
    from navtactic.artifacts import atomic_write_json, package_versions
    from navtactic.nav.export import plot_route, write_routes

    out_dir.mkdir(parents=True, exist_ok=True)
    write_routes(out_dir / "ego.rou.xml", result.edges)
    plot_route(
        graph,
        result.routes,
        out_dir / "route.png",
        closed=result.closed,
        title=f"{Path(graph.source).name}: {len(result.routes) - 1} re-plans",
    )
    if controller is not None:
        from navtactic.sumo.picture import drive_gif, drive_png

        drive_png(graph, result, controller.tally, out_dir / "drive.png")
        drive_gif(controller.tally, out_dir / "drive.gif", title=result.driver)
    atomic_write_json(out_dir / "drive.json", {**result.to_dict(), "versions": package_versions()})
