//! A plain Algorithm 1, the baseline the benchmark times the kernels against.
//!
//! Each cell holds the list of (path, first step) of the paths that cross it, in
//! compressed sparse rows, as the paper's Algorithm 1 and MRPT's collision grid do;
//! a query takes, path by path, the least step over the occupied cells' lists. No
//! windows, no vectors, no pruning: the table's own query must beat it.

use super::query::{check_len, QueryError};
use super::CollisionTable;
use crate::grid::Occupancy;

/// A [`CollisionTable`]'s entries for one footprint as plain lists per cell.
#[derive(Debug, Clone)]
pub struct PlainTable {
    /// Cell c's entries are `entries[offsets[c]..offsets[c+1]]`.
    offsets: Vec<u32>,
    /// (internal path, first step); a cell under the footprint at the start pose
    /// holds every path at step 0.
    entries: Vec<(u16, i16)>,
    /// Per internal path, the step it is free until on an empty grid.
    visible: Vec<i16>,
    /// Per internal path: its step count, step length [s], user index and horizon [s].
    steps: Vec<i16>,
    dt: Vec<f32>,
    order: Vec<u16>,
    horizon: Vec<f32>,
}

impl PlainTable {
    /// The lists of `table`'s footprint `footprint`.
    pub fn new(table: &CollisionTable, footprint: usize) -> Result<Self, QueryError> {
        let layer = table.layer(footprint)?;
        let nc = table.spec.cells();
        let np = table.len();
        let (mut offsets, mut entries) = (Vec::with_capacity(nc + 1), Vec::new());
        offsets.push(0u32);
        for c in 0..nc as u32 {
            if layer.is_zero(c) {
                entries.extend((0..np as u16).map(|k| (k, 0i16)));
            } else {
                layer.entries(c, |k, s| entries.push((k as u16, s)));
            }
            offsets.push(entries.len() as u32);
        }
        Ok(Self {
            offsets,
            entries,
            visible: layer.visible.clone(),
            steps: table.steps.clone(),
            dt: table.dt.clone(),
            order: table.order.clone(),
            horizon: table
                .order
                .iter()
                .map(|&u| table.paths.paths()[u as usize].horizon as f32)
                .collect(),
        })
    }

    /// Memory of the lists [bytes].
    pub fn bytes(&self) -> usize {
        self.offsets.len() * 4 + self.entries.len() * 4
    }

    /// Collision-free time of every path [s], user order, against the static cells of
    /// `occ` (the same grid as the table's; its timed cells are not looked at): the
    /// same times as [`CollisionTable::query`] gives, bit for bit. `steps` is working
    /// memory.
    pub fn query(
        &self,
        occ: &Occupancy,
        steps: &mut Vec<i16>,
        out: &mut [f32],
    ) -> Result<(), QueryError> {
        check_len(out.len(), self.order.len())?;
        steps.clear();
        steps.extend_from_slice(&self.visible);
        for &c in occ.cells() {
            let Some(&[a, b]) = self.offsets.get(c as usize..c as usize + 2) else {
                continue;
            };
            for &(k, s) in &self.entries[a as usize..b as usize] {
                let t = &mut steps[k as usize];
                *t = (*t).min(s);
            }
        }
        for k in 0..self.order.len() {
            out[self.order[k] as usize] = if steps[k] == self.steps[k] {
                self.horizon[k]
            } else {
                steps[k] as f32 * self.dt[k]
            };
        }
        Ok(())
    }
}
