"""Example 1 (mirrors crates/radhar/examples/01_corridor.rs): build the paper's table
(1000 paths, 2 cm, 9.8 m x 7 m) and check a corridor: walls 0.9 m either side of the
chair and a 0.4 m box 2 m ahead.

Run: `.venv/bin/python examples/01_corridor.py` (after `make develop`).
"""

import time

import numpy as np

import radhar

spec = radhar.GridSpec.paper()
paths = radhar.PathSet.paper_1000()
t0 = time.perf_counter()
table = radhar.CollisionTable.build(paths, [radhar.Footprint.wheelchair()], spec)
print(f"built in {time.perf_counter() - t0:.3f} s, {table.nbytes / 1e6:.2f} MB")

xs = np.arange(-4.9 + 0.01, 4.9, 0.02)
walls = np.concatenate([np.c_[xs, np.full_like(xs, 0.91)], np.c_[xs, np.full_like(xs, -0.91)]])
bx, by = np.meshgrid(np.arange(2.01, 2.4, 0.02), np.arange(-0.19, 0.2, 0.02))
cells = spec.cells_of_points(np.concatenate([walls, np.c_[bx.ravel(), by.ravel()]]))

out = np.empty(len(table), dtype=np.float32)  # reused: the query allocates nothing
free_time = table.query(cells, out=out)
free_length = table.free_length(free_time)
v = paths.array[:, 0]
best = int(np.argmax(np.where(v > 0, free_length, -1)))
print(f"{len(cells)} occupied cells; {int((free_time >= 4.0).sum())} of {len(table)} paths free for 4 s")
print(f"longest forward path: v = {paths.array[best, 0]:.2f} m/s, omega = {paths.array[best, 1]:.3f} rad/s, "
      f"free for {free_time[best]:.2f} s ({free_length[best]:.2f} m)")
