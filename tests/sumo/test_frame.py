"""The corridor's frame on SUMO's roads (navtactic.sumo.frame), on hand-made geometry: no SUMO runs.

The frame reads four things of SUMO's lanes (``ls.lane.getShape``, ``getLength``, ``getWidth`` and
``getLinks``, whose tuples are libsumo's: approached lane, priority, open, foe, approached internal lane,
state, direction, length); :class:`Lanes` gives them from plain shapes. Every expected value below is worked
out from the shapes themselves (a straight line, a circle's arc, a junction's straight pieces), not from the
frame's own output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.nav.corridor import Segment
from navtactic.sumo.frame import RouteFrame

WIDTH = 4.0
"""The corridor's lane width [m]."""


class Lanes:
    """libsumo's ``lane`` domain over hand-made lanes: ``{id: (shape, length, width, [(to, via), ...])}``."""

    def __init__(self, lanes: dict[str, tuple[list[tuple[float, float]], float, float, list[tuple[str, str]]]]):
        self.lanes = lanes

    def getShape(self, lane: str):
        return tuple(self.lanes[lane][0])

    def getLength(self, lane: str) -> float:
        return self.lanes[lane][1]

    def getWidth(self, lane: str) -> float:
        return self.lanes[lane][2]

    def getLinks(self, lane: str):
        return tuple((to, True, True, False, via, "M", "s", 0.0) for to, via in self.lanes[lane][3])


class Sumo:
    def __init__(self, lanes: dict) -> None:
        self.lane = Lanes(lanes)


def segment(edge: str, length: float, lanes: int, continues: dict[int, tuple[int, ...]]) -> Segment:
    return Segment(edge, length, 20.0, lanes, continues)


def left_of(x: float, y: float, direction: float, lat: float) -> tuple[float, float]:
    """The point ``lat`` metres left of (x, y) for travel in ``direction`` [rad, counter-clockwise from east]."""
    return x - math.sin(direction) * lat, y + math.cos(direction) * lat


def sumo_angle(direction: float) -> float:
    """SUMO's angle [degrees, clockwise from north] of a direction [rad, counter-clockwise from east]."""
    return (90.0 - math.degrees(direction)) % 360.0


def angle_diff(a: float, b: float) -> float:
    """|a - b| in degrees, on the circle."""
    return abs((a - b + 180.0) % 360.0 - 180.0)


# -- a straight edge -------------------------------------------------------------------------------
# One edge "s" along x from (0, 0) to (100, 0): SUMO lane 0 (the right one) at y = -4.8, lane 1 at y = -1.6,
# both 3.2 m wide; lane 1 is the corridor's lane 0 (the corridor counts from the left), lane 0 its lane 1.
# Lane 0's SUMO length is 120 m, set apart from its 100 m shape (SUMO allows a length of its own).


STRAIGHT = {
    "s_0": ([(0.0, -4.8), (100.0, -4.8)], 120.0, 3.2, []),
    "s_1": ([(0.0, -1.6), (100.0, -1.6)], 100.0, 3.2, []),
}


def straight() -> RouteFrame:
    frame = RouteFrame(Sumo(STRAIGHT), [segment("s", 100.0, 2, {0: (), 1: ()})], [[1, 0]])
    frame.place([2.0], WIDTH)  # the corridor's lane 0 at y = 2, lane 1 at y = 6
    return frame


def test_a_straight_edge_in_the_corridor():
    frame = straight()
    # on lane 1 (the corridor's 0), 30 m in, 0.8 m left of its centre, heading 5 degrees right of east
    x, y, heading = frame.to_corridor("s_1", 30.0, 0.8, 95.0)
    assert x == pytest.approx(30.0, abs=1e-9)
    assert y == pytest.approx(2.0 - 0.8 * WIDTH / 3.2, abs=1e-9)  # left is smaller y; 3.2 m of SUMO is 4 m here
    assert heading == pytest.approx(math.radians(5.0), abs=1e-9)  # to the right is positive
    # on lane 0 (the corridor's 1), whose SUMO length is 120 m: SUMO's 60 m are the edge's 50 m
    x, y, heading = frame.to_corridor("s_0", 60.0, -0.4, 80.0)
    assert x == pytest.approx(50.0, abs=1e-9)
    assert y == pytest.approx(6.0 + 0.4 * WIDTH / 3.2, abs=1e-9)
    assert heading == pytest.approx(math.radians(-10.0), abs=1e-9)
    assert frame.to_corridor("ramp_0", 10.0, 0.0, 90.0) is None  # a lane off the route is not in the frame


def test_a_straight_edge_in_sumo():
    frame = straight()
    pose = frame.to_sumo(30.0, 2.0 - 1.0, math.radians(-3.0), 0)  # 1 m left of lane 0's centre, 3 degrees left
    assert (pose.lane, pose.edge, pose.index) == ("s_1", "s", 1)
    assert pose.pos == pytest.approx(30.0, abs=1e-9)
    assert (pose.x, pose.y) == pytest.approx((30.0, -1.6 + 1.0 * 3.2 / WIDTH), abs=1e-9)
    assert pose.angle == pytest.approx(87.0, abs=1e-9)
    pose = frame.to_sumo(50.0, 6.3, 0.0, 1)  # on lane 0: the edge's 50 m are SUMO's 60 m, its shape's 50 m
    assert (pose.lane, pose.pos) == ("s_0", pytest.approx(60.0, abs=1e-9))
    assert (pose.x, pose.y) == pytest.approx((50.0, -4.8 - 0.3 * 3.2 / WIDTH), abs=1e-9)
    assert frame.to_sumo(50.0, 40.0, 0.0, 1).lane == "s_0"  # far to the right: the rightmost lane
    assert frame.to_sumo(50.0, -40.0, 0.0, 0).lane == "s_1"
    assert frame.segments() == [
        {"edge": "s", "length": 100.0, "speed_limit": 20.0, "lanes": 2, "continues": {"0": [], "1": []}}
    ]


def test_the_heading_of_a_lane_that_runs_west_is_wrapped():
    """Lane and car directions either side of west differ by less than a turn: the heading is in (-pi, pi]."""
    ls = Sumo({"w_0": ([(100.0, 0.0), (0.0, 0.0)], 100.0, 3.2, [])})
    frame = RouteFrame(ls, [segment("w", 100.0, 1, {0: ()})], [[0]])
    frame.place([0.0], WIDTH)
    # 5 degrees north of west: to the right of a car that drives west
    _, _, heading = frame.to_corridor("w_0", 50.0, 0.0, 275.0)
    assert heading == pytest.approx(math.radians(5.0), abs=1e-9)
    _, _, heading = frame.to_corridor("w_0", 50.0, 0.0, 263.0)
    assert heading == pytest.approx(math.radians(-7.0), abs=1e-9)
    pose = frame.to_sumo(50.0, 0.0, math.radians(5.0), 0)
    assert (pose.x, pose.y, pose.angle) == pytest.approx((50.0, 0.0, 275.0), abs=1e-9)


# -- a curved edge ---------------------------------------------------------------------------------
# One edge "c" that turns left through a quarter circle about (0, 50): lane 1 (the left, the corridor's 0)
# on radius 48.4 m, lane 0 (the right, the corridor's 1) on radius 51.6 m, both 3.2 m wide, each drawn as a
# polyline of 181 points (chords of half a degree: 0.5 mm from the circle). The edge is as long as lane 0.
CENTRE = np.array([0.0, 50.0])
RADII = {0: 51.6, 1: 48.4}
"""SUMO lane index -> the radius of its centre line [m]."""


def arc(radius: float, theta: float) -> tuple[float, float]:
    """The point at angle ``theta`` along the turn on a circle of ``radius`` about CENTRE."""
    return float(CENTRE[0] + radius * math.sin(theta)), float(CENTRE[1] - radius * math.cos(theta))


CURVED = {  # SUMO's length: the arc's
    f"c_{i}": ([arc(r, t) for t in np.linspace(0.0, math.pi / 2, 181)], math.pi / 2 * r, 3.2, [])
    for i, r in RADII.items()
}


def curved() -> RouteFrame:
    frame = RouteFrame(Sumo(CURVED), [segment("c", math.pi / 2 * RADII[0], 2, {0: (), 1: ()})], [[1, 0]])
    frame.place([0.0], WIDTH)
    return frame


def test_a_curved_edge_in_the_corridor():
    frame = curved()
    inner, outer = math.pi / 2 * RADII[1], math.pi / 2 * RADII[0]
    # a third of the way along the inner lane, 0.5 m left of it, pointing 2 degrees right of the lane
    s = inner / 3
    theta = s / RADII[1]
    x, y, heading = frame.to_corridor("c_1", s, 0.5, sumo_angle(theta) + 2.0)
    assert x == pytest.approx(s * outer / inner, abs=1e-9)  # the inner lane's metres stretched to the edge's
    assert y == pytest.approx(0.0 - 0.5 * WIDTH / 3.2, abs=1e-9)
    assert heading == pytest.approx(math.radians(2.0), abs=math.radians(0.3))  # chords of 0.5 degrees
    # on the outer lane at 70% of it, pointing along the turn: the corridor's x is its lane position
    s = 0.7 * outer
    x, y, heading = frame.to_corridor("c_0", s, 0.0, sumo_angle(s / RADII[0]))
    assert (x, y) == pytest.approx((s, WIDTH), abs=1e-9)
    assert heading == pytest.approx(0.0, abs=math.radians(0.3))


def test_a_curved_edge_in_sumo():
    frame = curved()
    inner, outer = math.pi / 2 * RADII[1], math.pi / 2 * RADII[0]
    for x in (0.0, 10.0, 0.5 * outer, outer - 1.0):
        # 1 m left of the corridor's lane 0 (the inner lane) and 0.8 m right of its lane 1, along the lanes
        for lane, y, radius, lat in ((0, -1.0, RADII[1], 1.0 * 3.2 / WIDTH), (1, WIDTH + 0.8, RADII[0], -0.8 * 0.8)):
            pose = frame.to_sumo(x, y, 0.0, lane)
            s = x * (inner if lane == 0 else outer) / outer
            theta = s / radius
            assert pose.lane == f"c_{1 - lane}" and pose.pos == pytest.approx(s, abs=1e-9)
            # left of the lane is towards the turn's centre: the car stands on radius (lane's) - lat
            assert math.dist((pose.x, pose.y), CENTRE) == pytest.approx(radius - lat, abs=0.005)
            assert math.dist((pose.x, pose.y), arc(radius - lat, theta)) < 0.02
            assert angle_diff(pose.angle, sumo_angle(theta)) < 0.3


# -- a junction ------------------------------------------------------------------------------------
# Edge "a" (x 0..100): SUMO lanes 0, 1, 2 at y = -4.8, -1.6, 1.6, 3.2 m wide; its left lane (2, the corridor's
# lane 0) ends at the junction. Edge "b" (x 120..220): lanes 0, 1 at y = -5.4, -1.8, 3.6 m wide. Across
# the junction lane a_1 reaches b_1 on two internal lanes, ":J_0_0" (100 -> 110) and ":J_1_0" (110 -> 120),
# each 10 m in SUMO, the second one reached as the first's approached internal lane (an internal junction);
# a_0 reaches b_0 on ":J_2_0" and b_1 on ":J_3_0", one straight piece each. The corridor lays b's lanes beside
# a's lanes 1 and 0 (its lanes 0 and 1 at y = 4 and 8), so its junction is a_1's crossing (the first pair of
# lanes that continue): 20 m; on ":J_3_0" the corridor's lane centre moves from a_0's (8) to b_1's (4).
J2 = math.hypot(20.0, 0.6)
J3 = math.hypot(20.0, 3.0)


JUNCTION = {
    "a_0": ([(0.0, -4.8), (100.0, -4.8)], 100.0, 3.2, [("b_0", ":J_2_0"), ("b_1", ":J_3_0")]),
    "a_1": ([(0.0, -1.6), (100.0, -1.6)], 100.0, 3.2, [("b_1", ":J_0_0")]),
    "a_2": ([(0.0, 1.6), (100.0, 1.6)], 100.0, 3.2, []),
    ":J_0_0": ([(100.0, -1.6), (110.0, -1.7)], 10.0, 3.2, [("b_1", ":J_1_0")]),
    ":J_1_0": ([(110.0, -1.7), (120.0, -1.8)], 10.0, 3.6, [("b_1", "")]),
    ":J_2_0": ([(100.0, -4.8), (120.0, -5.4)], J2, 3.2, [("b_0", "")]),
    ":J_3_0": ([(100.0, -4.8), (120.0, -1.8)], J3, 3.2, [("b_1", "")]),
    "b_0": ([(120.0, -5.4), (220.0, -5.4)], 100.0, 3.6, []),
    "b_1": ([(120.0, -1.8), (220.0, -1.8)], 100.0, 3.6, []),
}


def junction(lane_change: bool = True) -> RouteFrame:
    """The junction's frame; without ``lane_change``, a_0 reaches only b_0 (the route's lanes as SUMO connects
    them: a lane change across the junction is SUMO's own ":J_3_0")."""
    a = segment("a", 100.0, 3, {1: (0,), 2: (0, 1) if lane_change else (1,)})
    frame = RouteFrame(Sumo(JUNCTION), [a, segment("b", 100.0, 2, {0: (), 1: ()})], [[2, 1, 0], [1, 0]])
    frame.place([0.0, WIDTH], WIDTH)  # a's lanes at y = 0, 4, 8; b's at 4, 8
    return frame


def test_the_junction_lies_between_its_edges():
    frame = junction()
    assert [s["length"] for s in frame.segments()] == [120.0, 100.0]  # edge a and the 20 m junction after it
    assert list(frame.starts) == [0.0, 120.0]
    chain = frame.chains[0][(1, 0)]
    assert chain.lanes == [":J_0_0", ":J_1_0"]
    assert frame.chains[0][(2, 1)].lanes == [":J_2_0"] and frame.chains[0][(2, 0)].lanes == [":J_3_0"]
    x, y, _ = frame.to_corridor("b_1", 30.0, 0.0, 90.0)
    assert (x, y) == pytest.approx((150.0, WIDTH), abs=1e-9)


def test_a_junction_lane_in_the_corridor():
    frame = junction()
    # 5 m into the second piece: 15 of the crossing's 20 m; the width there 3/4 of the way from 3.2 to 3.6
    x, y, heading = frame.to_corridor(":J_1_0", 5.0, 0.9, 90.0)
    assert x == pytest.approx(100.0 + 15.0, abs=1e-9)
    assert y == pytest.approx(WIDTH - 0.9 * WIDTH / (0.25 * 3.2 + 0.75 * 3.6), abs=1e-9)
    assert heading == pytest.approx(math.atan2(-0.1, 10.0), abs=1e-9)  # the piece bends right, the car points east
    # halfway across a_0 -> b_0: the crossing's share, laid on the corridor's 20 m; the lane centre stays at 8
    x, y, heading = frame.to_corridor(":J_2_0", J2 / 2, 0.0, sumo_angle(math.atan2(-0.6, 20.0)))
    assert (x, y) == pytest.approx((110.0, 2 * WIDTH), abs=1e-9)
    assert heading == pytest.approx(0.0, abs=1e-9)
    # a quarter across a_0 -> b_1 (a lane change across the junction): a quarter of the way from 8 to 4
    x, y, _ = frame.to_corridor(":J_3_0", J3 / 4, 0.4, 90.0)
    assert x == pytest.approx(105.0, abs=1e-9)
    assert y == pytest.approx(0.75 * 2 * WIDTH + 0.25 * WIDTH - 0.4 * WIDTH / (0.75 * 3.2 + 0.25 * 3.6), abs=1e-9)
    assert frame.to_corridor(":K_0_0", 1.0, 0.0, 90.0) is None  # another junction's lane


def test_a_junction_lane_in_sumo():
    frame = junction()
    pose = frame.to_sumo(115.0, WIDTH, 0.0, 1)  # the corridor's lane 1 at 3/4 of the crossing
    assert pose.lane == ":J_1_0" and pose.pos == pytest.approx(5.0, abs=1e-9)
    assert (pose.x, pose.y) == pytest.approx((115.0, -1.75), abs=0.01)
    assert angle_diff(pose.angle, sumo_angle(math.atan2(-0.1, 10.0))) < 1e-6
    pose = frame.to_sumo(110.0, 2 * WIDTH + 0.5, 0.0, 2)  # the corridor's lane 2 halfway, 0.5 m right
    direction = math.atan2(-0.6, 20.0)
    assert pose.lane == ":J_2_0" and pose.pos == pytest.approx(J2 / 2, abs=1e-9)
    assert (pose.x, pose.y) == pytest.approx(left_of(110.0, -5.1, direction, -0.5 * 3.4 / WIDTH), abs=0.01)
    # from the same lane, a car nearer b_1's side of the crossing is on ":J_3_0": at 3/4 of it, 0.2 m left
    pose = frame.to_sumo(115.0, 0.25 * 2 * WIDTH + 0.75 * WIDTH - 0.2, 0.0, 2)
    direction = math.atan2(3.0, 20.0)
    assert pose.lane == ":J_3_0" and pose.pos == pytest.approx(0.75 * J3, abs=1e-9)
    assert (pose.x, pose.y) == pytest.approx(left_of(115.0, -2.55, direction, 0.2 * 3.5 / WIDTH), abs=0.01)
    assert frame.to_sumo(110.0, 0.0, 0.0, 0) is None  # lane 0 ends with edge a: nowhere to be in the junction
    assert frame.to_sumo(99.0, 0.0, 0.0, 0).lane == "a_2"  # before the junction it is still there


def test_a_lane_the_route_needs_but_sumo_does_not_connect_is_refused():
    ls = Sumo(
        {
            "a_0": ([(0.0, 0.0), (100.0, 0.0)], 100.0, 3.2, [("x_0", "")]),
            "b_0": ([(100.0, 0.0), (200.0, 0.0)], 100.0, 3.2, []),
        }
    )
    with pytest.raises(NavtacticError, match="no connection from lane a_0 to lane b_0"):
        RouteFrame(ls, [segment("a", 100.0, 1, {0: (0,)}), segment("b", 100.0, 1, {0: ()})], [[0], [0]])


# -- the round trip --------------------------------------------------------------------------------
def on_shape(shape: list[tuple[float, float]], length: float, pos: float, lat: float) -> tuple[float, float, float]:
    """Where SUMO draws a vehicle at lane position ``pos`` and lateral offset ``lat`` on a lane of ``shape`` and
    SUMO ``length``: the point at the same share of the polyline, ``lat`` to its left; and the direction of the
    polyline's piece there [rad, counter-clockwise from east]."""
    pts = np.asarray(shape)
    d = np.hypot(*np.diff(pts, axis=0).T)
    g = pos / length * d.sum()
    k = min(int(np.searchsorted(np.cumsum(d), g)), len(d) - 1)
    t = (g - d[:k].sum()) / d[k]
    (x0, y0), (x1, y1) = pts[k], pts[k + 1]
    direction = math.atan2(y1 - y0, x1 - x0)
    return (*left_of(x0 + t * (x1 - x0), y0 + t * (y1 - y0), direction, lat), direction)


@pytest.mark.parametrize(
    ("make", "geometry", "lanes"),
    [
        # each lane with the corridor lane a car on it is in
        (straight, STRAIGHT, {"s_0": 1, "s_1": 0}),
        (curved, CURVED, {"c_0": 1, "c_1": 0}),
        (
            lambda: junction(lane_change=False),
            JUNCTION,
            {"a_0": 2, "a_1": 1, "a_2": 0, ":J_0_0": 1, ":J_1_0": 1, ":J_2_0": 2, "b_0": 1, "b_1": 0},
        ),
    ],
    ids=["straight", "curved", "junction"],
)
def test_sumo_to_the_corridor_and_back(make, geometry, lanes):
    """A SUMO position taken into the corridor and back lands within 0.05 m of where it was: the same lane,
    lane position and point, the same angle. (Where two junction lanes leave one lane, as ":J_2_0" and ":J_3_0"
    do, the way back takes the one whose centre is nearer in the corridor: a car left of ":J_2_0" near its start
    is on ":J_3_0", as it is in SUMO; so the junction is taken without that lane change here.)"""
    frame = make()
    for lane, corridor_lane in lanes.items():
        shape, length = geometry[lane][0], geometry[lane][1]
        for share in (0.02, 0.3, 0.5, 0.77, 0.98):
            pos = share * length
            for lat, turn in ((0.0, 0.0), (0.7, 4.0), (-0.9, -6.0)):
                x, y, direction = on_shape(shape, length, pos, lat)
                angle = sumo_angle(direction) + turn
                there = frame.to_corridor(lane, pos, lat, angle)
                assert there is not None, lane
                pose = frame.to_sumo(*there, corridor_lane)
                assert pose is not None, (lane, pos, lat)
                assert (pose.lane, pose.pos) == (lane, pytest.approx(pos, abs=0.05)), (lane, pos, lat)
                assert math.dist((pose.x, pose.y), (x, y)) < 0.05, (lane, pos, lat, pose)
                assert angle_diff(pose.angle, angle) < 1e-6, (lane, pos, lat, pose)
