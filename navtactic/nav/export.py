"""Route outputs: a SUMO .rou.xml that sumo/sumo-gui can replay, and a PNG of the network with routes."""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from navtactic.artifacts import atomic_write, atomic_write_text
from navtactic.nav.graph import RoadGraph


def routes_xml(
    edges: list[str],
    vehicle: str = "ego",
    depart: float = 0.0,
    vtype: str = "DEFAULT_VEHTYPE",
    color: str = "1,0,0",
) -> str:
    """A routes file with one vehicle driving ``edges``."""
    vt = "" if vtype == "DEFAULT_VEHTYPE" else f" type={quoteattr(vtype)}"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">\n'
        f'    <vehicle id={quoteattr(vehicle)} depart="{depart:.2f}" color="{color}"{vt}>\n'
        f"        <route edges={quoteattr(' '.join(edges))}/>\n"
        "    </vehicle>\n</routes>\n"
    )


def write_routes(path: str | Path, edges: list[str], **kwargs) -> Path:
    return atomic_write_text(path, routes_xml(edges, **kwargs))


def plot_route(
    graph: RoadGraph,
    routes: list[list[str]],
    path: str | Path,
    closed: list[str] | None = None,
    title: str | None = None,
    trajectory: tuple | None = None,
    events: list[dict] | None = None,
) -> Path:
    """Draw the network in grey, each route in colour (the first in red) and closed edges as black crosses; with
    ``trajectory`` ``(xy, speeds)`` the car's path coloured by its speed, zoomed to it, and ``events`` (dicts with
    ``event``, ``X``, ``Y``) marked where they happened."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(8, 8))
    ax.add_collection(LineCollection(graph.shapes, colors="#bbbbbb", linewidths=0.6))
    colors = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd"]
    for k, edges in enumerate(routes):
        segs = [graph.shapes[graph.index[e]] for e in edges if e in graph.index]
        label = "route" if k == 0 else f"re-plan {k}"
        ax.add_collection(
            LineCollection(segs, colors=colors[k % len(colors)], linewidths=2.5 - 0.3 * min(k, 3), label=label)
        )
        if segs:
            ax.plot(*segs[0][0], "o", color="green", ms=8)
            ax.plot(*segs[-1][-1], "*", color="black", ms=12)
    for e in closed or []:
        if e in graph.index:
            shape = graph.shapes[graph.index[e]]
            mid = shape[len(shape) // 2]
            ax.plot(mid[0], mid[1], "x", color="black", ms=12, mew=3)
    ax.autoscale()
    if trajectory is not None and len(trajectory[0]):
        xy, speeds = np.asarray(trajectory[0], dtype=float), np.asarray(trajectory[1], dtype=float)
        path_ = ax.scatter(xy[:, 0], xy[:, 1], c=speeds, cmap="viridis", s=4, zorder=3)
        fig.colorbar(path_, ax=ax, shrink=0.6, label="speed [m/s]")
        pad = 60.0
        ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
        ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    marks = {
        "lane change": ("^", "#1f77b4"),
        "near miss": ("X", "#ff7f0e"),
        "re-plan": ("o", "#9467bd"),
        "red light": ("s", "#d62728"),
    }
    shown: set[str] = set()
    for ev in events or []:
        if "X" not in ev:
            continue
        marker, color = marks.get(ev["event"], ("*", "black"))
        tag = None if ev["event"] in shown else ev["event"]
        shown.add(ev["event"])
        ax.plot(ev["X"], ev["Y"], marker, color=color, ms=9, mec="black", mew=0.6, zorder=4, label=tag)
    ax.set_aspect("equal")
    ax.set_title(title or Path(graph.source).name)
    ax.legend(loc="best")
    ax.set_xticks([])
    ax.set_yticks([])
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, bbox_inches="tight", format="png"))
    plt.close(fig)
    return Path(path)
