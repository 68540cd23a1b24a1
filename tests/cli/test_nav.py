"""The navigation CLI end to end, and its answers to bad input: exit code, one sentence, no traceback."""

from __future__ import annotations

import gzip
import json

import pytest

from tests.conftest import assert_clean_error
from tests.nav.conftest import edge_sum


def test_route_json(nets, cli, tmp_path):
    png, rou = tmp_path / "r.png", tmp_path / "r.rou.xml"
    p = cli(
        "route",
        str(nets["plain"]),
        "--from",
        "a",
        "--to",
        "out",
        "--metric",
        "length",
        "--json",
        "--plot",
        str(png),
        "--rou",
        str(rou),
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["edges"] == ["a", "b", "c", "out"] and out["settled"] >= 4
    assert out["cost"] == pytest.approx(edge_sum(nets["plain"], out["edges"], "length"), abs=1e-6)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert 'edges="a b c out"' in rou.read_text()
    p = cli("route", str(nets["plain"]), "--from", "a", "--to", "out", "--close", "c", "--json")
    assert json.loads(p.stdout.strip().splitlines()[-1])["edges"] == ["a", "d", "e", "out"]


def test_networks_list(cli):
    p = cli("networks", "list", "--json")
    assert p.returncode == 0, p.stderr
    rows = {r["name"]: r for r in json.loads(p.stdout.strip().splitlines()[-1])["networks"]}
    assert rows["DRT"]["geo"] is True and rows["DRT"]["junctions"] > 500
    assert rows["cross"]["geo"] is False
    assert "grid-100" in rows


def test_missing_file_and_unknown_name(cli, tmp_path):
    assert_clean_error(cli("route", str(tmp_path / "nope.net.xml"), "--from", "a", "--to", "b"), 2, "neither a file")
    assert_clean_error(cli("route", "DRTT", "--from", "a", "--to", "b"), 2, "did you mean DRT")


def test_truncated_and_non_sumo_files(nets, cli, tmp_path):
    text = nets["plain"].read_text()
    cut = tmp_path / "cut.net.xml"
    cut.write_text(text[: len(text) // 2])
    assert_clean_error(cli("route", str(cut), "--from", "a", "--to", "out"), 2, "truncated")
    cutgz = tmp_path / "cut.net.xml.gz"
    cutgz.write_bytes(gzip.compress(text.encode())[:300])
    assert_clean_error(cli("route", str(cutgz), "--from", "a", "--to", "out"), 2)
    other = tmp_path / "other.xml"
    other.write_text("<?xml version='1.0'?><routes><vehicle id='x'/></routes>")
    assert_clean_error(cli("route", str(other), "--from", "a", "--to", "out"), 2, "not a SUMO network")
    binary = tmp_path / "bin.net.xml"
    binary.write_bytes(bytes(range(256)) * 4)
    assert_clean_error(cli("route", str(binary), "--from", "a", "--to", "out"), 2)


def test_entity_expansion_is_refused(cli, tmp_path):
    bomb = tmp_path / "bomb.net.xml"
    bomb.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE net [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>\n<net><edge id="&b;"/></net>\n'
    )
    assert_clean_error(cli("route", str(bomb), "--from", "a", "--to", "b"), 2, "refusing")


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (["--from", "x", "--to", "out"], 2, ("start edge x",)),
        (["--from", "ot", "--to", "a"], 2, ("did you mean", "out")),
        (["--from", "a", "--to", "bus"], 2, ("may not be used", "passenger")),
        (["--from", "a", "--to", "a"], 2, ("same edge",)),
        (["--from", "out", "--to", "a"], 1, ("no route",)),
        (["--from", "a", "--to", "out", "--close", "zz"], 2, ("cannot close zz",)),
        (["--from", "a", "--to", "out", "--close", "junction:E"], 1, ("no route", "closures")),
        (["--from", "a", "--to", "out", "--close", "out"], 1, ("target edge out is closed",)),
        (["--from", "a", "--to", "out", "--metric", "speed"], 2, ("metric",)),
        (["--from", "a", "--to", "out", "--algo", "bfs"], 2, ("algorithm",)),
    ],
)
def test_bad_route_requests(nets, cli, args, code, words):
    assert_clean_error(cli("route", str(nets["detour"]), *args), code, *words)
