"""A short libsumo drive under SUMO's own models (in a child process: one simulation per process) with a closure
ahead of the car, and a closure of an edge the network does not have."""

from __future__ import annotations

import json

from tests.conftest import assert_clean_error
from tests.nav.conftest import edge_sum


def test_drive_replans_around_closure_and_arrives(nets, cli, tmp_path):
    out = tmp_path / "drive"
    p = cli(
        "drive",
        str(nets["detour"]),
        "--from",
        "a",
        "--to",
        "out",
        "--close-at",
        "2:d",
        "--traffic",
        "5",
        "--seed",
        "1",
        "--out",
        str(out),
        "--json",
    )
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["arrived"] is True and r["replans"] == 1 and r["closed"] == ["d"]
    assert r["edges"] == ["a", "b", "c", "out"]  # the fastest route went over d; re-planned over b and c
    # the driven distance is the route's length (within the lane ends), at most 10 m/s on a, b, c and out
    length = edge_sum(nets["detour"], ["a", "b", "c", "out"], "length")
    assert abs(r["distance"] - length) < 0.1 * length
    assert r["travel_time"] >= r["distance"] / 10.0
    assert 'edges="a b c out"' in (out / "ego.rou.xml").read_text()
    assert (out / "route.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "drive.json").read_text())["replans"] == 1


def test_drive_bad_closure(nets, cli):
    p = cli("drive", str(nets["detour"]), "--from", "a", "--to", "out", "--close-at", "5:nowhere")
    assert_clean_error(p, 2, "nowhere")
