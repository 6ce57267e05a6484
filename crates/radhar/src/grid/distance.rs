//! Euclidean distance transform of a local grid (Felzenszwalb & Huttenlocher, 2012).

use super::GridSpec;

/// Distance [m] from each cell centre to the nearest occupied cell centre, row-major
/// (ny, nx) like the grid; `f32::INFINITY` everywhere when no cell is occupied.
///
/// Exact for cell centres, in O(cells): a 1-D transform along each row, then along
/// each column. `out` and `work` are resized as needed and reused.
pub fn distance_transform(
    spec: &GridSpec,
    occupied: &[u32],
    out: &mut Vec<f32>,
    work: &mut DistanceScratch,
) {
    let (nx, ny) = (spec.nx as usize, spec.ny as usize);
    out.clear();
    if occupied.is_empty() {
        out.resize(nx * ny, f32::INFINITY);
        return;
    }
    let inf = 1e20f64;
    let g = &mut work.g;
    g.clear();
    g.resize(nx * ny, inf);
    for &c in occupied {
        g[c as usize] = 0.0;
    }
    let n = nx.max(ny);
    work.f.resize(n, 0.0);
    work.d.resize(n, 0.0);
    work.v.resize(n, 0);
    work.z.resize(n + 1, 0.0);
    for j in 0..ny {
        work.f[..nx].copy_from_slice(&g[j * nx..(j + 1) * nx]);
        dt_1d(&work.f[..nx], &mut work.d[..nx], &mut work.v, &mut work.z);
        g[j * nx..(j + 1) * nx].copy_from_slice(&work.d[..nx]);
    }
    for i in 0..nx {
        for j in 0..ny {
            work.f[j] = g[j * nx + i];
        }
        dt_1d(&work.f[..ny], &mut work.d[..ny], &mut work.v, &mut work.z);
        for j in 0..ny {
            g[j * nx + i] = work.d[j];
        }
    }
    let r = spec.resolution;
    out.extend(g.iter().map(|&s| {
        if s >= inf {
            f32::INFINITY
        } else {
            (s.sqrt() * r) as f32
        }
    }));
}

/// Reusable working memory of [`distance_transform`].
#[derive(Debug, Default, Clone)]
pub struct DistanceScratch {
    g: Vec<f64>,
    f: Vec<f64>,
    d: Vec<f64>,
    v: Vec<usize>,
    z: Vec<f64>,
}

/// Squared distance transform of the sampled function `f` (lower envelope of parabolas).
fn dt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let inf = 1e20f64;
    // Skip cells at "infinity": they never shape the envelope.
    let mut k: isize = -1;
    for q in 0..n {
        if f[q] >= inf {
            continue;
        }
        loop {
            if k < 0 {
                k = 0;
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            let p = v[k as usize];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k as usize] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k as usize] = q;
            z[k as usize] = s;
            z[k as usize + 1] = f64::INFINITY;
            break;
        }
    }
    if k < 0 {
        d.fill(inf);
        return;
    }
    let mut kk = 0usize;
    for (q, dq_out) in d.iter_mut().enumerate().take(n) {
        while z[kk + 1] < q as f64 {
            kk += 1;
        }
        let p = v[kk];
        let dq = q as f64 - p as f64;
        *dq_out = dq * dq + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let spec = GridSpec::centred(0.1, 2.0, 1.4).unwrap();
        let occ = [3u32, 57, 200, 201, 279];
        let mut out = Vec::new();
        distance_transform(&spec, &occ, &mut out, &mut DistanceScratch::default());
        for c in 0..spec.cells() as u32 {
            let (i, j) = spec.ij(c);
            let want = occ
                .iter()
                .map(|&o| {
                    let (a, b) = spec.ij(o);
                    (((a - i).pow(2) + (b - j).pow(2)) as f64).sqrt() * 0.1
                })
                .fold(f64::INFINITY, f64::min);
            assert!((out[c as usize] as f64 - want).abs() < 1e-6, "cell {c}");
        }
        distance_transform(&spec, &[], &mut out, &mut DistanceScratch::default());
        assert!(out.iter().all(|d| d.is_infinite()));
    }
}
