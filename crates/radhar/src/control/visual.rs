//! Visual guidance: the collision-free paths around the chair, summed up for a
//! screen (the paper's second experiment type).
//!
//! The same encoding as the haptic guidance, drawn instead of felt: around the chair,
//! in `sectors` equal directions, how far from where it stands the chair can get that
//! way along one of the paths before a collision: each path counts for the bearing
//! of the point where its free stretch ends, with that point's distance.

use crate::paths::PathSet;

use super::{check_free_time, ControlError};

/// Most directions a screen is given (0.1° each).
pub const MAX_SECTORS: usize = 3600;

/// Free reach per direction around the chair [m]: entry `s` covers the bearings
/// [−π + s·2π/n, −π + (s+1)·2π/n) [rad] (0 = straight ahead, positive to the left);
/// 0 where no path goes that way. `free_time` [s] is the table's query, path order.
pub fn sector_lengths(
    paths: &PathSet,
    free_time: &[f32],
    sectors: usize,
) -> Result<Vec<f64>, ControlError> {
    if !(1..=MAX_SECTORS).contains(&sectors) {
        return Err(ControlError::BadParameter(crate::params::ParamError::new(
            "sectors",
            sectors as f64,
            concat!("must be ", "from 1 to 3600"),
        )));
    }
    check_free_time(paths, free_time)?;
    let mut out = vec![0.0f64; sectors];
    let width = std::f64::consts::TAU / sectors as f64;
    for (p, &tf) in paths.paths().iter().zip(free_time) {
        if p.v == 0.0 {
            continue; // turning on the spot goes nowhere
        }
        let tf = (tf as f64).min(p.horizon);
        let end = p.pose_at(tf);
        let reach = end.x.hypot(end.y);
        if reach <= 0.0 {
            continue;
        }
        let bearing = end.y.atan2(end.x);
        let s = (((bearing + std::f64::consts::PI) / width) as usize).min(sectors - 1);
        out[s] = out[s].max(reach);
    }
    Ok(out)
}

/// What a screen of sector lengths (from [`sector_lengths`]) says of each path, as a
/// viewer reads it: the time [s] along the path before its point leaves the free
/// reach shown for its bearing, the lengths read `scale` [1] times as long as shown,
/// checked every `step` [s]; the horizon where it never leaves. Sectors that show
/// nothing (0) limit nothing, and neither does the screen for turns on the spot.
/// `out` is replaced (its allocation reused).
pub fn shown_free_time(
    paths: &PathSet,
    sectors: &[f64],
    scale: f64,
    step: f64,
    out: &mut Vec<f32>,
) -> Result<(), ControlError> {
    if sectors.is_empty() || sectors.len() > MAX_SECTORS {
        return Err(ControlError::BadParameter(crate::params::ParamError::new(
            "sectors",
            sectors.len() as f64,
            concat!("must be ", "from 1 to 3600"),
        )));
    }
    if let Some(bad) = sectors.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(ControlError::BadParameter(crate::params::ParamError::new(
            "sector length",
            *bad,
            concat!("must be ", "finite and ≥ 0 m"),
        )));
    }
    super::positive("scale", scale)?;
    super::positive("step", step)?;
    let n = sectors.len();
    let width = std::f64::consts::TAU / n as f64;
    out.clear();
    out.extend(paths.paths().iter().map(|p| {
        if p.v == 0.0 {
            return p.horizon as f32;
        }
        let mut t = step;
        while t <= p.horizon + 1e-9 {
            let at = p.pose_at(t.min(p.horizon));
            let reach = at.x.hypot(at.y);
            let s = (((at.y.atan2(at.x) + std::f64::consts::PI) / width) as usize).min(n - 1);
            let shown = sectors[s];
            if shown > 0.0 && reach > shown * scale {
                return (t - step) as f32;
            }
            t += step;
        }
        p.horizon as f32
    }));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{CollisionTable, QueryScratch};
    use crate::geometry::Footprint;
    use crate::grid::{GridSpec, Occupancy};

    #[test]
    fn a_wall_ahead_shortens_the_front_sectors_only() {
        let paths = PathSet::grid(9, 15, 1.0, 1.0, 3.0).unwrap();
        let spec = GridSpec::centred(0.05, 8.0, 8.0).unwrap();
        let table = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).unwrap();
        let wall: Vec<[f64; 2]> = (0..80).map(|k| [1.5, -2.0 + 0.05 * k as f64]).collect();
        let mut free = vec![0f32; paths.len()];
        let mut scratch = QueryScratch::default();
        let query = |occ: &Occupancy, free: &mut Vec<f32>, scratch: &mut QueryScratch| {
            table.query(occ, 0, scratch, free).unwrap();
        };
        query(&Occupancy::empty(&spec), &mut free, &mut scratch);
        let open = sector_lengths(&paths, &free, 12).unwrap();
        query(
            &Occupancy::from_points(&spec, &wall).unwrap(),
            &mut free,
            &mut scratch,
        );
        let walled = sector_lengths(&paths, &free, 12).unwrap();
        // Sectors 5 and 6 of 12 cover bearings [−30°, 30°): ahead. The wall's face is
        // at 1.5 m, the chair's front 0.2 m ahead of its origin.
        for s in [5, 6] {
            assert!(open[s] > 2.5 && walled[s] < 1.45, "{open:?} {walled:?}");
        }
        // Behind (bearings ±180°): reverse paths, untouched.
        assert_eq!(open[0], walled[0]);
        assert!(open[0] > 0.5);
        assert!(sector_lengths(&paths, &free, 0).is_err());
        assert!(sector_lengths(&paths, &free, MAX_SECTORS + 1).is_err());
        free[3] = f32::NAN;
        assert!(matches!(
            sector_lengths(&paths, &free, 12),
            Err(ControlError::BadFreeTime { index: 3, .. })
        ));
        assert!(sector_lengths(&paths, &free[1..], 12).is_err());

        // Read back, the screen stops the paths into the wall before it, leaves the
        // ones behind free, and reading it as longer frees more.
        let mut read = Vec::new();
        shown_free_time(&paths, &walled, 1.0, 0.1, &mut read).unwrap();
        let ahead = paths
            .paths()
            .iter()
            .position(|p| p.v == 1.0 && p.omega == 0.0)
            .unwrap();
        assert!(read[ahead] > 0.8 && read[ahead] < 1.45, "{}", read[ahead]);
        for (k, p) in paths.paths().iter().enumerate() {
            if p.v < 0.0 && p.omega == 0.0 {
                assert_eq!(read[k], p.horizon as f32);
            }
        }
        let mut longer = Vec::new();
        shown_free_time(&paths, &walled, 1.3, 0.1, &mut longer).unwrap();
        assert!(longer[ahead] > read[ahead]);
        assert!(read.iter().zip(&longer).all(|(a, b)| a <= b));
        assert!(shown_free_time(&paths, &[], 1.0, 0.1, &mut read).is_err());
        assert!(shown_free_time(&paths, &[f64::NAN], 1.0, 0.1, &mut read).is_err());
        assert!(shown_free_time(&paths, &walled, 0.0, 0.1, &mut read).is_err());
    }
}
