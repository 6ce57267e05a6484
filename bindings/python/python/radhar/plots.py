"""Figures in the paper's manner, with matplotlib.

* :func:`plans_figure` -- the paper's Fig. 2: (a) every local plan cut where it
  collides, shaded by its collision-free length, over the occupied cells; (b) the same
  plans shaded by posterior probability, with the driver's actual future path drawn
  over them.
* :func:`force_field_figure` -- the paper's Fig. 10: the collision-free paths, and the
  haptic guidance the driver feels over the joystick's workspace.

Example::

    from radhar import plots, sim
    ep = sim.make_episode("doorway")
    ...
    fig = plots.plans_figure(table, ep.local_cells(), free_time, posterior, future=xy)
    fig.savefig("fig2.png")
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

import radhar

__all__ = ["force_field_figure", "plans_figure"]


def _arcs(paths: np.ndarray, free_time: np.ndarray, samples: int = 24) -> np.ndarray:
    """Points (P, samples, 2) [m, robot frame] of each path up to its free time."""
    v, w = paths[:, 0:1], paths[:, 1:2]
    t = free_time[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
    th = w * t
    small = np.abs(w) < 1e-9
    safe = np.where(small, 1.0, w)
    x = np.where(small, v * t, v / safe * np.sin(th))
    y = np.where(small, 0.0, v / safe * (1 - np.cos(th)))
    return np.stack([x, y], axis=2)


def plans_figure(
    table: radhar.CollisionTable,
    cells: npt.ArrayLike,
    free_time: npt.ArrayLike,
    posterior: npt.ArrayLike,
    *,
    future: npt.ArrayLike | None = None,
    extent: float = 3.0,
) -> Any:
    """The paper's Fig. 2 for one tick: two panels of the robot-centred scene.

    `cells` are the occupied cells of the local grid, `free_time` [s] and `posterior`
    one value per path; `future` (k, 2) [m, robot frame] is the path the chair actually
    drove next. Returns the matplotlib Figure (the caller saves or shows it).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    paths = table.paths.array
    ft = np.asarray(free_time, dtype=np.float64)
    post = np.asarray(posterior, dtype=np.float64)
    if ft.shape != (len(paths),) or post.shape != (len(paths),):
        raise ValueError(f"free_time and posterior need one value per path ({len(paths)})")
    arcs = _arcs(paths, ft)
    length = np.abs(paths[:, 0]) * ft
    centres = table.spec.cell_centres(np.asarray(cells, dtype=np.uint32))
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    panels = [
        ("(a) local plans adapted to the obstacles", length, "viridis", "collision-free length [m]"),
        ("(b) plans shaded by posterior probability", post, "magma_r", "posterior probability"),
    ]
    for ax, (title, value, cmap, label) in zip(axes, panels):
        ax.scatter(centres[:, 0], centres[:, 1], s=1, c="0.3", marker="s", label="occupied cells")
        order = np.argsort(value)  # the most telling plans drawn last, on top
        lc = LineCollection(list(arcs[order]), array=value[order], cmap=cmap, linewidths=1.0)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label=label, shrink=0.8)
        if future is not None and ax is axes[1]:
            f = np.asarray(future, dtype=np.float64)
            ax.plot(f[:, 0], f[:, 1], color="tab:cyan", lw=2.5, label="actual future path")
            ax.legend(loc="lower left", fontsize=8)
        fp = table.footprints[0].polygons[0]
        ax.fill(fp[:, 0], fp[:, 1], color="0.8", zorder=0)
        ax.set(xlim=(-extent, extent), ylim=(-extent, extent), aspect="equal", title=title)
        ax.set_xlabel("x [m] (forward)")
        ax.set_ylabel("y [m] (left)")
    return fig


def force_field_figure(
    table: radhar.CollisionTable,
    cells: npt.ArrayLike,
    free_time: npt.ArrayLike,
    *,
    guidance: radhar.HapticGuidance | None = None,
    resolution: int = 41,
    extent: float = 3.0,
) -> Any:
    """The paper's Fig. 10 for one scene: (a) the collision-free paths over the
    occupied cells, shaded by their free length; (b) the haptic guidance over the
    joystick's workspace -- the freedom field the stick is tuned from (shaded) and
    the motor force the driver feels (arrows, [N]) on a `resolution` × `resolution`
    grid of deflections. Returns the matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    guidance = guidance or radhar.HapticGuidance()
    paths = table.paths.array
    ft = np.asarray(free_time, dtype=np.float32)
    if ft.shape != (len(paths),):
        raise ValueError(f"free_time needs one value per path ({len(paths)})")
    axis = np.linspace(-1.0, 1.0, resolution)
    turn, fwd = np.meshgrid(axis, axis)
    inside = np.hypot(fwd, turn) <= 1.0
    grid = np.c_[fwd[inside], turn[inside]]
    force, freedom = guidance.field(table.paths, ft, grid)
    free_img = np.full(fwd.shape, np.nan)
    free_img[inside] = freedom
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    centres = table.spec.cell_centres(np.asarray(cells, dtype=np.uint32))
    a.scatter(centres[:, 0], centres[:, 1], s=1, c="0.3", marker="s")
    length = np.abs(paths[:, 0]) * ft
    order = np.argsort(length)
    lc = LineCollection(
        list(_arcs(paths, ft.astype(np.float64))[order]), array=length[order], cmap="viridis", lw=1.0
    )
    a.add_collection(lc)
    fig.colorbar(lc, ax=a, label="collision-free length [m]", shrink=0.8)
    fp = table.footprints[0].polygons[0]
    a.fill(fp[:, 0], fp[:, 1], color="0.8", zorder=0)
    a.set(xlim=(-extent, extent), ylim=(-extent, extent), aspect="equal", title="(a) collision-free paths")
    a.set_xlabel("x [m] (forward)")
    a.set_ylabel("y [m] (left)")
    # The joystick seen from above: turn left to the left, forward up.
    im = b.imshow(
        free_img,
        origin="lower",
        extent=(1, -1, -1, 1),
        cmap="RdYlGn",
        vmin=0,
        vmax=1,
        interpolation="nearest",
    )
    fig.colorbar(im, ax=b, label="freedom (1 = paths free for 2 m and more)", shrink=0.8)
    step = max(1, resolution // 14)
    pick = (np.abs(np.round((grid + 1) / 2 * (resolution - 1))) % step == 0).all(axis=1)
    b.quiver(
        grid[pick, 1], grid[pick, 0], force[pick, 1], force[pick, 0], angles="xy", color="k", width=0.004
    )
    b.set(
        xlim=(1, -1),
        ylim=(-1, 1),
        aspect="equal",
        title="(b) haptic guidance: freedom and motor force [N]",
        xlabel="turn deflection (left)",
        ylabel="forward deflection",
    )
    return fig
