"""Where the chair's footprint, put at a scenario's start and goals, overlaps its world.

An episode counts a contact as soon as the footprint meets an occupied cell of the
rasterised world, so a start inside a wall collides on the first tick (0.01 s) and a goal
inside a box cannot be reached. :func:`overlaps` finds such poses before anything runs
(``radhar scenario check`` refuses them) and names what is in the way: the scenario's
walls, boxes, polygons and circles by name, the map file, or the world's bounds.

The footprint is sampled: its inside on a grid of at most half a cell and its outline
at a quarter of a cell [m], each point looked up in the raster the episode uses. A
contact only along a sliver thinner than that spacing can be missed; nothing is
reported that the raster does not hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

import radhar

__all__ = ["footprint_points", "overlaps"]


def _inside_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Which `points` (n, 2) lie inside the closed polygon `poly` (m, 2) (even-odd rule)."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def footprint_points(footprint: radhar.Footprint, step: float) -> np.ndarray:
    """Points [m, robot frame] inside the footprint every `step` [m] and along its
    outline every `step` / 2 [m], as an (n, 2) array."""
    out = []
    for poly in footprint.polygons:
        p = np.asarray(poly, dtype=np.float64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        xs = np.arange(lo[0], hi[0] + step, step)
        ys = np.arange(lo[1], hi[1] + step, step)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        out.append(grid[_inside_polygon(grid, p)])
        for a, b in zip(p, np.roll(p, -1, axis=0)):
            n = max(2, math.ceil(float(np.hypot(*(b - a))) / (step / 2)) + 1)
            out.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.concatenate(out)


def _occupied(world: radhar.World, pts: np.ndarray) -> np.ndarray:
    """Whether each world point's raster cell is occupied (outside the raster counts)."""
    occ = np.asarray(world.occupancy)
    x0, y0, _, _ = world.extent
    r = world.resolution
    i = np.floor((pts[:, 0] - x0) / r).astype(np.int64)
    j = np.floor((pts[:, 1] - y0) / r).astype(np.int64)
    ny, nx = occ.shape
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    out = np.ones(len(pts), dtype=bool)
    out[ok] = occ[j[ok], i[ok]] != 0
    return out


def _shapes(world_doc: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """(label, membership test of world points given a margin [m]) of every drawn obstacle."""
    shapes: list[tuple[str, Any]] = []

    def label(kind: str, k: int, item: Mapping[str, Any]) -> str:
        name = item.get("name")
        return f"{kind} {name!r}" if name else f"{kind}s[{k}]"

    for k, w in enumerate(world_doc.get("walls", [])):
        h = float(w["thickness"]) / 2.0
        pts = np.asarray(w["points"], dtype=np.float64)
        segments = [(a, b) for a, b in zip(pts[:-1], pts[1:]) if np.hypot(*(b - a)) > 0]

        def wall(p: np.ndarray, margin: float, segments: Any = segments, h: float = h) -> np.ndarray:
            hit = np.zeros(len(p), dtype=bool)
            for a, b in segments:  # the rectangle of a segment, its ends capped by h (as rasterised)
                d = b - a
                length = float(np.hypot(*d))
                u = d / length
                along = (p - a) @ u
                across = (p - a) @ np.array([-u[1], u[0]])
                hit |= (np.abs(along - length / 2) <= length / 2 + h + margin) & (
                    np.abs(across) <= h + margin
                )
            return hit

        shapes.append((label("wall", k, w), wall))
    for k, b in enumerate(world_doc.get("boxes", [])):
        c = np.asarray(b["centre"], dtype=np.float64)
        hx, hy = float(b["size"][0]) / 2, float(b["size"][1]) / 2
        ca, sa = math.cos(float(b["angle"])), math.sin(float(b["angle"]))

        def box(
            p: np.ndarray,
            margin: float,
            c: Any = c,
            hx: float = hx,
            hy: float = hy,
            ca: float = ca,
            sa: float = sa,
        ) -> np.ndarray:
            q = p - c
            lx, ly = q[:, 0] * ca + q[:, 1] * sa, -q[:, 0] * sa + q[:, 1] * ca
            return (np.abs(lx) <= hx + margin) & (np.abs(ly) <= hy + margin)

        shapes.append((label("box", k, b), box))
    for k, g in enumerate(world_doc.get("polygons", [])):
        poly = np.asarray(g["points"], dtype=np.float64)

        def polygon(p: np.ndarray, margin: float, poly: Any = poly) -> np.ndarray:
            hit = _inside_polygon(p, poly)
            if margin > 0:  # or within `margin` of an edge
                for a, b in zip(poly, np.roll(poly, -1, axis=0)):
                    d = b - a
                    t = np.clip(((p - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
                    hit |= np.hypot(*(p - (a + t[:, None] * d)).T) <= margin
            return hit

        shapes.append((label("polygon", k, g), polygon))
    for k, c in enumerate(world_doc.get("circles", [])):
        centre, radius = np.asarray(c["centre"], dtype=np.float64), float(c["radius"])

        def circle(p: np.ndarray, margin: float, centre: Any = centre, radius: float = radius) -> np.ndarray:
            return np.asarray(np.hypot(*(p - centre).T) <= radius + margin)

        shapes.append((label("circle", k, c), circle))
    return shapes


def overlaps(
    scenario: radhar.Scenario, world: radhar.World, footprint: radhar.Footprint | None = None
) -> list[dict[str, Any]]:
    """The start and goals where `footprint` (default the upright wheelchair) meets an
    occupied cell of `world` (the scenario rasterised).

    :returns: one ``{"pose": "start" or the goal's name, "field": "start" or
        "goals[k].pose", "at": [x, y, theta] (m, m, rad), "overlaps": [what, ...]}`` per
        such pose, in the scenario's order; ``overlaps`` names the drawn obstacles met
        (``wall 'name'``; within a cell of it, as rasterised, says so), ``the map FILE``
        or ``outside world.bounds``.
    """
    fp = footprint or radhar.Footprint.wheelchair()
    r = world.resolution
    local = footprint_points(fp, min(r / 2, 0.01))
    doc = scenario.to_dict()
    world_doc = doc["world"]
    shapes = _shapes(world_doc)
    bounds = world_doc.get("bounds")
    poses: list[tuple[str, str, Sequence[float]]] = [("start", "start", list(scenario.start))]
    for k, g in enumerate(doc["goals"]):
        pose = g["pose"]
        name = g.get("name") or f"goal {k}"
        poses.append((f"goal {name!r}", f"goals[{k}].pose", [pose["x"], pose["y"], pose.get("theta", 0.0)]))
    out = []
    for what, field, (x, y, theta) in poses:
        c, s = math.cos(theta), math.sin(theta)
        pts = local @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        hit = _occupied(world, pts)
        if not hit.any():
            continue
        pts = pts[hit]
        names = [name for name, test in shapes if test(pts, 0.0).any()]
        explained = np.zeros(len(pts), dtype=bool)
        for _, test in shapes:
            explained |= test(pts, 0.0)
        rest = pts[~explained]
        if len(rest):
            if bounds is not None:
                x0, y0, x1, y1 = bounds
                outside = (rest[:, 0] <= x0) | (rest[:, 0] >= x1) | (rest[:, 1] <= y0) | (rest[:, 1] >= y1)
                if outside.any():
                    names.append("outside world.bounds")
                rest = rest[~outside]
            near = [name for name, test in shapes if name not in names and test(rest, r * math.sqrt(2)).any()]
            names += [f"{name} (within a cell of it, as rasterised at {r:g} m)" for name in near]
            for name, test in shapes:
                if len(rest):
                    rest = rest[~test(rest, r * math.sqrt(2))]
            if len(rest):
                names.append(
                    f"the map {scenario.map_path}" if scenario.map_path is not None else "an occupied cell"
                )
        out.append(
            {"pose": what, "field": field, "at": [float(x), float(y), float(theta)], "overlaps": names}
        )
    return out
