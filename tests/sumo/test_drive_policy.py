"""A tactical policy driving the SUMO ego: staged situations (tests/sumo/situations.py, in one child process) checked
in SUMO's own state, the frame's round trip, a re-plan around a closure with the drive's pictures, bad input."""

from __future__ import annotations

import json

import pytest

from navtactic.errors import NavtacticError
from tests.conftest import assert_clean_error, run_cli
from tests.sumo.staged import in_child

NAMES = (
    "slow-ahead-constant",
    "slow-ahead-idm",
    "close-behind",
    "lane-ends-lane",
    "lane-ends-idm",
    "round-trip",
)


@pytest.fixture(scope="module")
def staged() -> dict:
    """Every staged drive, one after another in one child process."""
    return in_child(*NAMES)


@pytest.mark.slow  # a staged SUMO drive (the six run in one child process, about 25 s); .ci/run runs them
def test_a_policy_that_ignores_traffic_drives_into_the_slow_car_and_sumo_sees_it(staged):
    d = staged["slow-ahead-constant"]
    figures, last = d["result"]["tactical"], d["rows"][-1]
    assert figures["end"] == "collision" and not d["result"]["arrived"]
    assert {"event": "sumo collision", "other": "slow"}.items() <= figures["events"][-2].items()
    # in SUMO both stand in the same lane, the ego's front past the slow car's rear (5 m behind its front)
    assert last["lane"] == last["slow_lane"] == "ab_1"
    assert last["pos"] > last["slow_pos"] - 5.0
    assert all(r["speed"] == pytest.approx(25.0, abs=0.01) for r in d["rows"])  # it never braked


@pytest.mark.slow  # a staged SUMO drive (the six run in one child process, about 25 s); .ci/run runs them
def test_idm_mobil_passes_the_slow_car_without_touching_it(staged):
    d = staged["slow-ahead-idm"]
    assert d["result"]["arrived"] and d["result"]["tactical"]["end"] == "route completed"
    assert d["result"]["edges"] == ["ab", "bc", "cd"]
    # whenever the two share a lane the ego stays behind the slow car's rear
    shared = [r for r in d["rows"] if r.get("slow_lane") == r["lane"]]
    assert all(r["pos"] < r["slow_pos"] - 5.0 for r in shared if r["pos"] < r["slow_pos"])
    passed = [r for r in d["rows"] if r.get("slow_lane") and r["pos"] > r["slow_pos"] and r["lane"].startswith("ab")]
    assert passed and all(r["lane"] != r["slow_lane"] for r in passed[:5])  # it overtook in another lane


@pytest.mark.slow  # a staged SUMO drive (the six run in one child process, about 25 s); .ci/run runs them
def test_standing_closer_than_sumos_min_gap_is_no_collision_touching_is(staged):
    d = staged["close-behind"]
    figures, last = d["result"]["tactical"], d["rows"][-1]
    assert figures["end"] == "time limit" and not figures["collision"]
    assert not [e for e in figures["events"] if "collision" in e["event"]]
    # it stands behind the standing car in its lane, closer than SUMO's minGap (2.5 m) but not touching it
    assert last["lane"] == last["slow_lane"] and last["speed"] == 0.0
    assert 0.0 < last["slow_pos"] - 5.0 - last["pos"] < 2.5


@pytest.mark.slow  # a staged SUMO drive (the six run in one child process, about 25 s); .ci/run runs them
def test_lane_keeping_drives_to_the_end_of_its_lane_idm_mobil_merges_away(staged):
    kept = staged["lane-ends-lane"]
    assert kept["result"]["tactical"]["end"] == "missed lane"
    assert kept["rows"][-1]["lane"] == "bc_2"  # SUMO's leftmost lane of bc, the one that ends at C
    assert kept["rows"][-1]["pos"] > 250.0  # of 300 m
    merged = staged["lane-ends-idm"]
    assert merged["result"]["arrived"]
    on_bc = [r["lane"] for r in merged["rows"] if r["lane"].startswith("bc_")]
    assert on_bc and on_bc[-1] != "bc_2" and merged["rows"][-1]["lane"].startswith("cd_")


@pytest.mark.slow  # a staged SUMO drive (the six run in one child process, about 25 s); .ci/run runs them
def test_the_frame_puts_the_ego_where_sumo_then_finds_it_through_curves_and_junctions(staged):
    d = staged["round-trip"]
    rows = [r for r in d["rows"] if "placed" in r]
    assert len(rows) > 300 and any(r["lane"].startswith(":") for r in rows)  # it crossed junctions
    assert max(r["placed"] for r in rows) < 0.01  # [m] SUMO stands the ego where moveToXY put it
    for r in rows:
        assert r["back"] is not None
        x, y, heading = r["back"]
        assert abs(x - r["front"][0]) < 0.05 and abs(y - r["front"][1]) < 0.05  # [m]
        assert abs(heading - r["heading"]) < 1e-3  # [rad]


def test_a_closure_ahead_re_plans_and_the_policy_drives_on_along_the_new_route(tmp_path):
    from PIL import Image

    from navtactic.nav.networks import resolve_network

    net = str(resolve_network("detour"))
    p = run_cli(
        "drive",
        net,
        "--from",
        "a",
        "--to",
        "out",
        "--close-at",
        "2:d",
        "--baseline",
        "idm",
        "--json",
        "--out",
        str(tmp_path),
        fresh=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["driver"] == "idm" and r["arrived"] and r["replans"] == 1 and r["closed"] == ["d"]
    assert r["edges"] == ["a", "b", "c", "out"]  # the fastest route went over d (as SUMO's own driver's test)
    events = [e["event"] for e in r["tactical"]["events"]]
    assert events == ["re-plan", "route completed"]
    assert 300 < r["distance"] < 420  # [m] the detour's a, b, c and out with their junctions
    # the pictures of the drive: its path and events over the network, its surroundings a frame every 2 decisions
    assert (tmp_path / "drive.png").read_bytes()[:4] == b"\x89PNG"
    gif = Image.open(tmp_path / "drive.gif")
    assert gif.n_frames == pytest.approx(r["travel_time"] / 0.2 / 2, abs=2)
    stored = json.loads((tmp_path / "drive.json").read_text())
    assert stored["tactical"]["events"] == r["tactical"]["events"] and stored["replans"] == 1


def test_a_decision_rate_that_does_not_divide_the_simulation_is_refused():
    from navtactic.highway.drivers import IDMDriver
    from navtactic.sumo.tactical import TacticalEgo

    with pytest.raises(NavtacticError, match="does not divide"):
        TacticalEgo(IDMDriver(), {"policy_frequency": 3}, seed=0, name="idm")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--policy", "results/thesis-sweeps-table-4-16/batch/policies/42789ccb70b53b47"], ["grid policy"]),
        (["--policy", "no-such-folder"], ["no-such-folder"]),
        (["--baseline", "ppo"], ["ppo", "baseline"]),
        (["--baseline", "idm", "--policy", "no-such-folder"], ["--policy", "--baseline"]),
        (["--baseline", "idm", "--along", "-1"], ["--along"]),
    ],
)
def test_bad_drives_are_one_sentence(args, words):
    p = run_cli("drive", "corridor-drop", "--from", "ab", "--to", "cd", *args)  # refused before SUMO starts
    assert_clean_error(p, 2, *words)
