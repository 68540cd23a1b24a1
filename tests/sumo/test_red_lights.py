"""Red lights in a tactical drive: the corridor has none, so a light that tells the ego's lane to stop stands in it
as a standing vehicle at the stop line (a staged drive of tests/sumo/situations.py, in a child process of its own
so that it runs beside the other staged drives)."""

from __future__ import annotations

from tests.sumo.staged import in_child


def test_idm_mobil_stands_at_red_lights():
    """Alone on the DRT route's first 1.2 km, IDM+MOBIL stops at every red light (without the stop line it ran 4 of
    them), waits for green and arrives."""
    d = in_child("lights-idm")["lights-idm"]
    figures = d["result"]["tactical"]
    assert d["result"]["arrived"] and figures["end"] == "route completed"
    assert figures["red_lights"] == 0 and figures["light_wait_s"] > 10.0
    assert d["result"]["travel_time"] > figures["light_wait_s"]
