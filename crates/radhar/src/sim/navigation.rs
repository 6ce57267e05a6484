//! The navigation field: the cost of the way to a goal through the free world, on a
//! coarse grid (Dijkstra over 8-connected cells), from which a driver model takes
//! where it means to go next.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::Point;
use crate::grid::GridSpec;

use super::world::World;

/// A cell of the Dijkstra frontier: its cost so far [m, weighted] and its index; the
/// heap pops the cheapest first (ties: the lowest index).
#[derive(Clone, Copy, PartialEq)]
struct Entry(f32, u32);
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Cost of the way to a goal through the free world [m, weighted], on a coarse grid: where the driver
/// means to go next. Cells closer than `clearance` [m] to an obstacle are avoided.
#[derive(Debug, Clone)]
pub struct NavigationField {
    spec: GridSpec,
    cost: Vec<f32>,
}

impl NavigationField {
    /// Dijkstra from `goal` [m] over 8-connected cells of `resolution` [m]; an error
    /// when no grid of that resolution covers the world (too fine, or not positive).
    pub fn new(
        world: &World,
        goal: Point,
        resolution: f64,
        clearance: f64,
    ) -> Result<Self, crate::grid::GridError> {
        let e = world.spec().extent();
        let spec = GridSpec::covering(resolution, e[0], e[1], e[2], e[3])?;
        let n = spec.cells();
        // Cells nearer than `clearance` are closed; those within `clearance` + 0.3 m
        // cost up to 3× more, so that the way keeps to the middle of doors.
        let weight: Vec<f32> = (0..n as u32)
            .map(|k| {
                let b = spec.cell_box(k);
                let d = world.distance_at([(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0]);
                if d < clearance {
                    f32::INFINITY
                } else {
                    (1.0 + 2.0 * ((clearance + 0.3 - d) / 0.3).max(0.0)) as f32
                }
            })
            .collect();
        let mut cost = vec![f32::INFINITY; n];
        let mut heap = BinaryHeap::new();
        if let Some(g) = spec.cell_of(goal) {
            cost[g as usize] = 0.0;
            heap.push(Entry(0.0, g));
        }
        let r = resolution as f32;
        let (nx, ny) = (spec.nx as i64, spec.ny as i64);
        while let Some(Entry(c, k)) = heap.pop() {
            if c > cost[k as usize] {
                continue;
            }
            let (i, j) = ((k as i64) % nx, (k as i64) / nx);
            for (di, dj, w) in NEIGHBOURS {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a >= nx || b >= ny {
                    continue;
                }
                let m = (b * nx + a) as usize;
                if weight[m].is_infinite() {
                    continue;
                }
                let nc = c + w * r * 0.5 * (weight[m] + weight[k as usize].min(3.0));
                if nc < cost[m] {
                    cost[m] = nc;
                    heap.push(Entry(nc, m as u32));
                }
            }
        }
        Ok(Self { spec, cost })
    }

    /// Cost to the goal from `p` [m, weighted near obstacles]; infinite where unreachable.
    pub fn cost(&self, p: Point) -> f64 {
        self.spec
            .cell_of(p)
            .map_or(f64::INFINITY, |k| self.cost[k as usize] as f64)
    }

    /// Heading of steepest descent at `p` [rad], if any neighbour is closer.
    pub fn descent(&self, p: Point) -> Option<f64> {
        let k = self.spec.cell_of(p)?;
        let here = self.cost[k as usize];
        let (i, j) = self.spec.ij(k);
        let mut best = (here, None);
        for (di, dj, _) in NEIGHBOURS {
            if let Some(m) = self.spec.index(i + di as i32, j + dj as i32) {
                let c = self.cost[m as usize];
                if c < best.0 {
                    best = (c, Some((dj as f64).atan2(di as f64)));
                }
            }
        }
        best.1
    }
}

const D: f32 = std::f32::consts::SQRT_2;
const NEIGHBOURS: [(i64, i64, f32); 8] = [
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, D),
    (1, -1, D),
    (-1, 1, D),
    (-1, -1, D),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn navigation_field_goes_round_a_wall() {
        let wall = vec![[1.0, -1.0], [1.1, -1.0], [1.1, 2.0], [1.0, 2.0]];
        let world = World::from_convex([-1.0, -2.0, 3.0, 2.0], 0.02, &[wall]).unwrap();
        let f = NavigationField::new(&world, [2.5, 0.0], 0.05, 0.3).unwrap();
        let c = f.cost([0.0, 0.0]);
        assert!(c > 2.5 + 1.0, "goes round the wall's open end: {c}");
        let a = f.descent([0.0, 0.0]).unwrap();
        assert!(a.sin() < 0.0, "heads for the gap below the wall: {a}");
    }
}
