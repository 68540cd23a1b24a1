"""Pictures of a SUMO drive under a tactical controller, drawn from what it recorded (no SUMO needed to draw):
the route with the ego's path and its events (:func:`drive_png`), and the ego's surroundings as an animated
GIF (:func:`drive_gif`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

WINDOW = 70.0
"""[m] Half the width of the GIF's view around the ego."""
SIZE = (560, 420)
"""[px] A GIF frame."""
WIDTH = 1.8
"""[m] A car's width as drawn (SUMO's passenger default)."""
LANE = 3.2
"""[m] A lane as drawn."""


def drive_png(graph, result, tally, path: str | Path) -> Path:
    """The network with the routes driven (and closures), the ego's path coloured by speed and its events."""
    from navtactic.nav.export import plot_route

    xy = np.array([s["ego"][:2] for s in tally.snapshots]).reshape(-1, 2)
    speeds = np.array([s["ego"][3] for s in tally.snapshots])
    title = f"{result.driver}: {result.tactical['end']}, {len(result.routes) - 1} re-plans"
    return plot_route(
        graph,
        result.routes,
        path,
        closed=result.closed,
        title=title,
        trajectory=(xy, speeds),
        events=result.tactical["events"],
    )


def _box(x: float, y: float, angle: float, length: float) -> np.ndarray:
    """The corners of a car whose front is at (x, y), heading ``angle`` (SUMO's degrees, clockwise from north)."""
    a = math.radians(90.0 - angle)
    d, n = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    front, back = np.array([x, y]), np.array([x, y]) - length * d
    w = 0.5 * WIDTH * n
    return np.array([front + w, front - w, back - w, back + w])


def drive_gif(tally, path: str | Path, every: int = 2, title: str = "") -> Path:
    """The ego's surroundings every ``every`` decisions: the route's lanes, the ego (red), the vehicles its
    corridor sees (blue) and the others in range (grey), with the time and the ego's speed."""
    from PIL import Image, ImageDraw

    from navtactic.artifacts import atomic_write

    scale = SIZE[0] / (2 * WINDOW)
    lanes = [np.asarray(p, dtype=float) for p in tally.lanes]
    frames = []
    for k, snap in enumerate(tally.snapshots[::every]):
        ex, ey, _, speed = snap["ego"]

        def px(points: np.ndarray, ex: float = ex, ey: float = ey) -> list[tuple[float, float]]:
            return [(SIZE[0] / 2 + (p[0] - ex) * scale, SIZE[1] / 2 - (p[1] - ey) * scale) for p in points]

        img = Image.new("RGB", SIZE, (236, 240, 232))
        draw = ImageDraw.Draw(img)
        near = [ln for ln in lanes if np.abs(ln - [ex, ey]).min(axis=0).max() < 2 * WINDOW]
        for ln in near:
            draw.line(px(ln), fill=(150, 150, 150), width=max(int(LANE * scale), 1), joint="curve")
        for ln in near:
            draw.line(px(ln), fill=(255, 255, 255), width=1)
        for x, y, angle, length, seen in snap["others"]:
            draw.polygon(px(_box(x, y, angle, length)), fill=(40, 90, 200) if seen else (120, 120, 120))
        draw.polygon(px(_box(ex, ey, snap["ego"][2], 5.0)), fill=(220, 30, 30))
        t = k * every * tally.period
        draw.text((8, 6), f"{title}  t = {t:5.1f} s   {speed:5.2f} m/s", fill=(0, 0, 0))
        frames.append(img)
    if not frames:
        frames = [Image.new("RGB", SIZE, (236, 240, 232))]
    duration = int(1000 * every * tally.period)
    atomic_write(
        path,
        lambda p: frames[0].save(p, format="GIF", save_all=True, append_images=frames[1:], duration=duration, loop=0),
    )
    return Path(path)
