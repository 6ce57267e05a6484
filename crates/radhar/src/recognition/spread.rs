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
//! square of the widths (1000 plans, on a Zen 3: about 380 µs an update at widths
//! 0.25, against 78 µs at 0.08), and had to drop weights to stay cheap. Other path
//! sets keep the sparse rows, cut below [`KERNEL_CUT`] of a plan's own weight.

/// Kernel weights below this fraction of a plan's own are dropped, on path sets
/// that are not a grid (sparse rows).
const KERNEL_CUT: f64 = 1e-3;

/// A grid needs no more cells than this many per plan; more, and it would be mostly
/// empty (then the sparse rows are cheaper).
const GRID_FILL: usize = 2;

/// Kernel weights below this are left out of the grid's products: far under a
/// rounding error of the plan's own weight (1), so the product is the full kernel's
/// to within rounding, and a narrow kernel costs less than a wide one.
const NEGLIGIBLE: f64 = 1e-18;

#[derive(Debug, Clone)]
pub(super) enum Spread {
    Grid(GridSpread),
    Sparse(SparseRows),
}

/// Plans on an `nv` × `nw` grid of commands.
#[derive(Debug, Clone)]
pub(super) struct GridSpread {
    nw: usize,
    /// Plan j's cell (row major, forward index first; a cell may hold several plans
    /// or none).
    cell: Vec<u32>,
    /// The 1-D kernels between the grid's forward values and between its turn values.
    v: Axis,
    w: Axis,
    /// 1 / column sum of the kernel, per plan.
    inv_col: Vec<f64>,
    /// Scratch: the input binned on the grid (then the result), and it spread along
    /// forward.
    binned: Vec<f64>,
    along_v: Vec<f64>,
}

/// The Gaussian kernel between one axis's sorted values, row major, with each row's
/// stretch of weights that are not negligible (they fall away from the diagonal, so
/// that stretch is one).
#[derive(Debug, Clone)]
struct Axis {
    n: usize,
    k: Vec<f64>,
    band: Vec<(usize, usize)>,
}

impl Axis {
    fn new(vals: &[f64], width: f64) -> Self {
        let n = vals.len();
        let mut k = Vec::with_capacity(n * n);
        let mut band = Vec::with_capacity(n);
        for &a in vals {
            let row = k.len();
            k.extend(
                vals.iter()
                    .map(|&b| (-0.5 * ((a - b) / width).powi(2)).exp()),
            );
            let r = &k[row..];
            let lo = r.iter().position(|&w| w >= NEGLIGIBLE).unwrap_or(0);
            let hi = r
                .iter()
                .rposition(|&w| w >= NEGLIGIBLE)
                .map_or(0, |h| h + 1);
            band.push((lo, hi));
        }
        Self { n, k, band }
    }

    /// Row `a`'s weights that are not negligible, and the index of the first.
    fn row(&self, a: usize) -> (usize, &[f64]) {
        let (lo, hi) = self.band[a];
        (lo, &self.k[a * self.n + lo..a * self.n + hi])
    }
}

/// Compressed rows of the column-normalised, cut kernel: plan i draws from plans
/// `cols[rows[i]..rows[i + 1]]` with weights `vals[..]`.
#[derive(Debug, Clone)]
pub(super) struct SparseRows {
    rows: Vec<u32>,
    cols: Vec<u32>,
    vals: Vec<f32>,
}

/// The distinct values of `xs`, sorted, and each x's index among them.
fn levels(xs: impl Iterator<Item = f64>) -> (Vec<f64>, Vec<usize>) {
    let xs: Vec<f64> = xs.collect();
    let mut vals = xs.clone();
    vals.sort_by(f64::total_cmp);
    vals.dedup();
    let idx = xs
        .iter()
        .map(|x| {
            vals.binary_search_by(|v| v.total_cmp(x))
                .expect("a value of xs")
        })
        .collect();
    (vals, idx)
}

impl Spread {
    /// The kernel of `width` [1] over the normalised commands `cmds` (finite).
    pub(super) fn new(cmds: &[[f64; 2]], width: [f64; 2]) -> Self {
        match GridSpread::new(cmds, width) {
            Some(g) => Self::Grid(g),
            None => Self::Sparse(SparseRows::new(cmds, width)),
        }
    }

    /// `out_i = Σ_j K_ij x_j` (`out` as long as `x`, one entry per plan).
    pub(super) fn apply(&mut self, x: &[f64], out: &mut [f64]) {
        match self {
            Self::Grid(g) => g.apply(x, out),
            Self::Sparse(s) => s.apply(x, out),
        }
    }

    /// Whether the product is the grid's (exact) one.
    #[cfg(test)]
    pub(super) fn is_grid(&self) -> bool {
        matches!(self, Self::Grid(_))
    }
}

impl GridSpread {
    /// `None` when the commands are no grid (more cells than [`GRID_FILL`] per plan).
    fn new(cmds: &[[f64; 2]], width: [f64; 2]) -> Option<Self> {
        let n = cmds.len();
        let (v_vals, v_idx) = levels(cmds.iter().map(|c| c[0]));
        let (w_vals, w_idx) = levels(cmds.iter().map(|c| c[1]));
        let (nv, nw) = (v_vals.len(), w_vals.len());
        if nv * nw > GRID_FILL * n {
            return None;
        }
        let mut g = Self {
            nw,
            cell: v_idx
                .iter()
                .zip(&w_idx)
                .map(|(&a, &b)| (a * nw + b) as u32)
                .collect(),
            v: Axis::new(&v_vals, width[0]),
            w: Axis::new(&w_vals, width[1]),
            inv_col: vec![1.0; n],
            binned: vec![0.0; nv * nw],
            along_v: vec![0.0; nv * nw],
        };
        // The kernel is symmetric: column j's sum is the kernel applied to all ones,
        // at j (spread while `inv_col` is 1).
        let mut col = vec![0.0; n];
        g.apply(&vec![1.0; n], &mut col);
        for (i, c) in g.inv_col.iter_mut().zip(&col) {
            *i = 1.0 / c; // ≥ 1: each plan's own weight
        }
        Some(g)
    }

    fn apply(&mut self, x: &[f64], out: &mut [f64]) {
        let nw = self.nw;
        self.binned.fill(0.0);
        for ((&c, &xj), &ic) in self.cell.iter().zip(x).zip(&self.inv_col) {
            self.binned[c as usize] += xj * ic;
        }
        // Along forward: row a of the result is Σ_b kv[a][b] · row b.
        self.along_v.fill(0.0);
        for (a, dst) in self.along_v.chunks_exact_mut(nw).enumerate() {
            let (lo, weights) = self.v.row(a);
            for (b, &k) in weights.iter().enumerate() {
                let src = &self.binned[(lo + b) * nw..(lo + b + 1) * nw];
                for (d, &s) in dst.iter_mut().zip(src) {
                    *d += k * s;
                }
            }
        }
        // Along turn, the same way (the kernel is symmetric, so row b of kw is its
        // column b): axpys with no chain of sums, which vectorise.
        self.binned.fill(0.0);
        for (src, dst) in self
            .along_v
            .chunks_exact(nw)
            .zip(self.binned.chunks_exact_mut(nw))
        {
            for (b, &s) in src.iter().enumerate() {
                if s == 0.0 {
                    continue;
                }
                let (lo, weights) = self.w.row(b);
                for (d, &k) in dst[lo..lo + weights.len()].iter_mut().zip(weights) {
                    *d += s * k;
                }
            }
        }
        for (o, &c) in out.iter_mut().zip(&self.cell) {
            *o = self.binned[c as usize];
        }
    }
}

impl SparseRows {
    fn new(cmds: &[[f64; 2]], width: [f64; 2]) -> Self {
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
        Self { rows, cols, vals }
    }

    fn apply(&self, x: &[f64], out: &mut [f64]) {
        for (o, w) in out.iter_mut().zip(self.rows.windows(2)) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            *o = self.cols[a..b]
                .iter()
                .zip(&self.vals[a..b])
                .map(|(&j, &v)| v as f64 * x[j as usize])
                .sum();
        }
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
