//! The transition prior's kernel product: the last posterior spread over plans with
//! similar commands, `s_i = Σ_j K_ij x_j`, with K the Gaussian kernel over the plans'
//! normalised commands, each column normalised (all of plan j's probability goes
//! somewhere).
//!
//! The kernel factors over the two axes, exp(−½(Δv/w_v)²) · exp(−½(Δω/w_ω)²), so on
//! a path set whose commands form a (forward, turn) grid (the paper's sets: 25 × 40 and
//! 5 × 40) the product is two small matrix products, one axis after the other:
//! O(n_v²·n_ω + n_v·n_ω²) whatever the widths (65,000 multiply-adds for 1000 plans),
//! and exact. A sparse product costs its number of kept weights, which grows with the
//! square of the widths (1000 plans: about 380 µs an update at widths 0.25, against
//! 78 µs at 0.08), and had to drop weights to stay cheap. Other path sets keep the
//! sparse rows, cut below [`KERNEL_CUT`] of a plan's own weight.

/// Kernel weights below this fraction of a plan's own are dropped, on path sets
/// that are not a grid (sparse rows).
pub(super) const KERNEL_CUT: f64 = 1e-3;

/// A grid needs no more cells than this many per plan; more, and it would be mostly
/// empty (then the sparse rows are cheaper).
const GRID_FILL: usize = 2;

#[derive(Debug, Clone)]
pub(super) enum Spread {
    /// Plans on an `nv` × `nw` grid of commands: plan j sits in cell `cell[j]` (row
    /// major, forward index first; a cell may hold several plans or none).
    Grid {
        nv: usize,
        nw: usize,
        cell: Vec<u32>,
        /// The 1-D kernels between the grid's forward values (`nv` × `nv`) and turn
        /// values (`nw` × `nw`), row major, and each row's stretch of weights that
        /// are not negligible.
        kv: Vec<f64>,
        kw: Vec<f64>,
        kv_band: Vec<(u32, u32)>,
        kw_band: Vec<(u32, u32)>,
        /// 1 / column sum of the kernel, per plan.
        inv_col: Vec<f64>,
        /// Scratch: the input binned on the grid (then the result), and it spread
        /// along forward.
        binned: Vec<f64>,
        along_v: Vec<f64>,
    },
    /// Compressed rows of the column-normalised, cut kernel: plan i draws from plans
    /// `cols[rows[i]..rows[i + 1]]` with weights `vals[..]`.
    Sparse {
        rows: Vec<u32>,
        cols: Vec<u32>,
        vals: Vec<f32>,
    },
}

/// The distinct values of `xs`, sorted, and each x's index among them; `None` when
/// there are more than `most`.
fn levels(xs: impl Iterator<Item = f64>, most: usize) -> Option<(Vec<f64>, Vec<usize>)> {
    let xs: Vec<f64> = xs.collect();
    let mut vals = xs.clone();
    vals.sort_by(f64::total_cmp);
    vals.dedup();
    if vals.len() > most {
        return None;
    }
    let idx = xs
        .iter()
        .map(|x| {
            vals.binary_search_by(|v| v.total_cmp(x))
                .expect("a value of xs")
        })
        .collect();
    Some((vals, idx))
}

/// Kernel weights below this are left out of the grid's products: far under a
/// rounding error of the plan's own weight (1), so the product is the full kernel's
/// to within rounding, and a narrow kernel costs less than a wide one.
const NEGLIGIBLE: f64 = 1e-18;

/// The 1-D Gaussian kernel of `width` between the sorted `vals`, row major, and per
/// row the range of columns where it is not negligible (the weights fall away from
/// the diagonal, so that range is one stretch).
fn kernel_1d(vals: &[f64], width: f64) -> (Vec<f64>, Vec<(u32, u32)>) {
    let mut k = Vec::with_capacity(vals.len() * vals.len());
    let mut band = Vec::with_capacity(vals.len());
    for &a in vals {
        let row = k.len();
        for &b in vals {
            let x = (a - b) / width;
            k.push((-0.5 * x * x).exp());
        }
        let r = &k[row..];
        let lo = r.iter().position(|&w| w >= NEGLIGIBLE).unwrap_or(0);
        let hi = r
            .iter()
            .rposition(|&w| w >= NEGLIGIBLE)
            .map_or(0, |h| h + 1);
        band.push((lo as u32, hi as u32));
    }
    (k, band)
}

impl Spread {
    /// The kernel of `width` [1] over the normalised commands `cmds` (finite).
    pub(super) fn new(cmds: &[[f64; 2]], width: [f64; 2]) -> Self {
        Self::grid(cmds, width).unwrap_or_else(|| Self::sparse(cmds, width))
    }

    fn grid(cmds: &[[f64; 2]], width: [f64; 2]) -> Option<Self> {
        let n = cmds.len();
        let (v_vals, v_idx) = levels(cmds.iter().map(|c| c[0]), n)?;
        let (w_vals, w_idx) = levels(cmds.iter().map(|c| c[1]), n)?;
        let (nv, nw) = (v_vals.len(), w_vals.len());
        if nv * nw > GRID_FILL * n {
            return None;
        }
        let cell: Vec<u32> = v_idx
            .iter()
            .zip(&w_idx)
            .map(|(&a, &b)| (a * nw + b) as u32)
            .collect();
        let ((kv, kv_band), (kw, kw_band)) =
            (kernel_1d(&v_vals, width[0]), kernel_1d(&w_vals, width[1]));
        let mut s = Self::Grid {
            nv,
            nw,
            cell,
            kv,
            kw,
            kv_band,
            kw_band,
            inv_col: vec![1.0; n],
            binned: vec![0.0; nv * nw],
            along_v: vec![0.0; nv * nw],
        };
        // The kernel is symmetric: column j's sum is the kernel applied to all ones,
        // at j. Spread with `inv_col` = 1 gives it.
        let mut col = vec![0.0; n];
        s.apply(&vec![1.0; n], &mut col);
        if let Self::Grid { inv_col, .. } = &mut s {
            for (i, c) in inv_col.iter_mut().zip(&col) {
                *i = 1.0 / c; // ≥ 1: each plan's own weight
            }
        }
        Some(s)
    }

    fn sparse(cmds: &[[f64; 2]], width: [f64; 2]) -> Self {
        let n = cmds.len();
        let [wv, ww] = width;
        let k = |a: [f64; 2], b: [f64; 2]| {
            let (x, y) = ((a[0] - b[0]) / wv, (a[1] - b[1]) / ww);
            (-0.5 * (x * x + y * y)).exp()
        };
        let col_sum: Vec<f64> = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| k(cmds[i], cmds[j]))
                    .filter(|&w| w >= KERNEL_CUT)
                    .sum()
            })
            .collect();
        let (mut rows, mut cols, mut vals) = (vec![0u32], Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..n {
                let w = k(cmds[i], cmds[j]);
                if w >= KERNEL_CUT {
                    cols.push(j as u32);
                    vals.push((w / col_sum[j]) as f32);
                }
            }
            rows.push(cols.len() as u32);
        }
        Self::Sparse { rows, cols, vals }
    }

    /// `out_i = Σ_j K_ij x_j` (`out` as long as `x`, one entry per plan).
    pub(super) fn apply(&mut self, x: &[f64], out: &mut [f64]) {
        match self {
            Self::Grid {
                nv,
                nw,
                cell,
                kv,
                kw,
                kv_band,
                kw_band,
                inv_col,
                binned,
                along_v,
            } => {
                let (nv, nw) = (*nv, *nw);
                binned.fill(0.0);
                for ((&c, &xj), &ic) in cell.iter().zip(x).zip(inv_col.iter()) {
                    binned[c as usize] += xj * ic;
                }
                // Along forward: row a of the result is Σ_b' kv[a][b'] · row b'.
                along_v.fill(0.0);
                for a in 0..nv {
                    let dst = &mut along_v[a * nw..(a + 1) * nw];
                    let (lo, hi) = (kv_band[a].0 as usize, kv_band[a].1 as usize);
                    for b in lo..hi {
                        let w = kv[a * nv + b];
                        for (d, &s) in dst.iter_mut().zip(&binned[b * nw..(b + 1) * nw]) {
                            *d += w * s;
                        }
                    }
                }
                // Along turn, the same way (the kernel is symmetric, so row b of kw is
                // its column b): axpys with no chain of sums, which vectorise.
                binned.fill(0.0);
                for a in 0..nv {
                    let src = &along_v[a * nw..(a + 1) * nw];
                    let dst = &mut binned[a * nw..(a + 1) * nw];
                    for ((&s, k), &(lo, hi)) in
                        src.iter().zip(kw.chunks_exact(nw)).zip(kw_band.iter())
                    {
                        if s == 0.0 {
                            continue;
                        }
                        let (lo, hi) = (lo as usize, hi as usize);
                        for (d, &w) in dst[lo..hi].iter_mut().zip(&k[lo..hi]) {
                            *d += s * w;
                        }
                    }
                }
                for (o, &c) in out.iter_mut().zip(cell.iter()) {
                    *o = binned[c as usize];
                }
            }
            Self::Sparse { rows, cols, vals } => {
                for (i, o) in out.iter_mut().enumerate() {
                    let (a, b) = (rows[i] as usize, rows[i + 1] as usize);
                    let mut s = 0.0f64;
                    for (&j, &w) in cols[a..b].iter().zip(&vals[a..b]) {
                        s += w as f64 * x[j as usize];
                    }
                    *o = s;
                }
            }
        }
    }

    /// Whether the product is the grid's (exact) one.
    #[cfg(test)]
    pub(super) fn is_grid(&self) -> bool {
        matches!(self, Self::Grid { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::PathSet;
    use crate::recognition::TransitionPrior;

    /// The dense product of the full kernel, column-normalised.
    fn dense(cmds: &[[f64; 2]], width: [f64; 2], x: &[f64]) -> Vec<f64> {
        let k = |a: [f64; 2], b: [f64; 2]| {
            let (p, q) = ((a[0] - b[0]) / width[0], (a[1] - b[1]) / width[1]);
            (-0.5 * (p * p + q * q)).exp()
        };
        let n = cmds.len();
        let col: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| k(cmds[i], cmds[j])).sum())
            .collect();
        (0..n)
            .map(|i| (0..n).map(|j| k(cmds[i], cmds[j]) / col[j] * x[j]).sum())
            .collect()
    }

    fn input(n: usize) -> Vec<f64> {
        // Uneven, positive, summing to 1.
        let raw: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 37) % 11) as f64).collect();
        let total: f64 = raw.iter().sum();
        raw.iter().map(|r| r / total).collect()
    }

    #[test]
    fn on_the_papers_grid_the_product_is_the_full_kernels() {
        for paths in [PathSet::paper_200(), PathSet::paper_1000()] {
            let cmds = TransitionPrior::default().commands(&paths);
            let x = input(cmds.len());
            for width in [[0.08, 0.08], [0.25, 0.08], [0.5, 0.5], [0.01, 2.0]] {
                let mut s = Spread::new(&cmds, width);
                assert!(s.is_grid(), "{} paths form a grid", cmds.len());
                let mut out = vec![0.0; cmds.len()];
                s.apply(&x, &mut out);
                let want = dense(&cmds, width, &x);
                for (i, (o, w)) in out.iter().zip(&want).enumerate() {
                    assert!(
                        (o - w).abs() <= 1e-12 * w.max(1e-3),
                        "plan {i}, {width:?}: {o} vs {w}"
                    );
                }
                // Columns normalised: the mass stays.
                let total: f64 = out.iter().sum();
                assert!((total - 1.0).abs() < 1e-12, "{width:?}: {total}");
            }
        }
    }

    #[test]
    fn plans_that_are_no_grid_keep_the_cut_sparse_rows() {
        // Commands scattered off any grid: every plan its own forward and turn value.
        let triples: Vec<[f64; 3]> = (0..60)
            .map(|k| {
                let a = k as f64 * 0.7;
                [0.9 * a.sin(), 0.8 * (1.3 * a).cos(), 3.0]
            })
            .collect();
        let paths = PathSet::from_triples(&triples).unwrap();
        let cmds = TransitionPrior::default().commands(&paths);
        let width = [0.3, 0.3];
        let mut s = Spread::new(&cmds, width);
        assert!(!s.is_grid());
        let x = input(cmds.len());
        let mut out = vec![0.0; cmds.len()];
        s.apply(&x, &mut out);
        let want = dense(&cmds, width, &x);
        // The cut drops weights under 10⁻³ of a plan's own: close, not exact.
        for (o, w) in out.iter().zip(&want) {
            assert!((o - w).abs() <= 2e-3 * w + 1e-6, "{o} vs {w}");
        }
        let total: f64 = out.iter().sum();
        assert!((total - 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_grid_with_plans_missing_or_repeated_is_still_exact() {
        // The paper's grid without its first ten plans, and with one plan twice.
        let all = PathSet::paper_200();
        let mut triples: Vec<[f64; 3]> = all.paths()[10..]
            .iter()
            .map(|p| [p.v, p.omega, p.horizon])
            .collect();
        triples.push([all.paths()[50].v, all.paths()[50].omega, 2.0]);
        let paths = PathSet::from_triples(&triples).unwrap();
        let cmds = TransitionPrior::default().commands(&paths);
        let width = [0.2, 0.1];
        let mut s = Spread::new(&cmds, width);
        assert!(s.is_grid());
        let x = input(cmds.len());
        let mut out = vec![0.0; cmds.len()];
        s.apply(&x, &mut out);
        for (o, w) in out.iter().zip(&dense(&cmds, width, &x)) {
            assert!((o - w).abs() <= 1e-12 * w.max(1e-3), "{o} vs {w}");
        }
    }
}
