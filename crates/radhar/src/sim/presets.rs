//! Built-in chairs: the default chair, and real powered chairs from their measured
//! figures. A preset is the chair's limits ([`ChairParams`]), its footprints (upright
//! and with the driver's left arm out, for the collision table), where its scanners
//! sit, and the recognition's full-deflection limits (the chair's own).
//!
//! ```
//! use radhar::sim::{ChairPreset, EpisodeConfig};
//! let whill = ChairPreset::named("whill_model_cr").unwrap();
//! let mut config = EpisodeConfig::default();
//! whill.apply(&mut config);
//! assert_eq!(config.chair.v_max, 1.667);
//! assert!(ChairPreset::named("tank").is_err());
//! ```

use crate::geometry::{Footprint, Polygon, Pose2};
use crate::params::ParamError;

use super::{ChairParams, EpisodeConfig};

/// Names of the built-in chairs, as configurations and suites write them.
pub const CHAIR_PRESETS: [&str; 2] = ["default", "whill_model_cr"];

/// A built-in chair.
#[derive(Debug, Clone, PartialEq)]
pub struct ChairPreset {
    /// Its name (one of [`CHAIR_PRESETS`]).
    pub name: &'static str,
    /// Limits and motor response.
    pub params: ChairParams,
    /// Footprint upright and with the driver's left arm out [m], robot frame (origin
    /// at the drive-axle midpoint).
    pub footprints: [Footprint; 2],
    /// Mounts of the three scanners `front_left`, `front_right`, `rear` [m, m, rad],
    /// robot frame.
    pub scanner_mounts: [(&'static str, Pose2); 3],
    /// Where the figures come from, and which are measured.
    pub source: &'static str,
}

impl ChairPreset {
    /// The preset named `name`; a [`ParamError`] at `preset` naming the presets
    /// otherwise.
    pub fn named(name: &str) -> Result<Self, ParamError> {
        match name {
            "default" => Ok(Self::default_chair()),
            "whill_model_cr" => Ok(Self::whill_model_cr()),
            _ => Err(ParamError::new(
                "preset",
                format!("{name:?}"),
                format!(
                    "is not a chair preset (one of {})",
                    CHAIR_PRESETS.join(", ")
                ),
            )),
        }
    }

    /// The default front-wheel-drive chair ([`ChairParams::default`],
    /// [`Footprint::wheelchair`], [`super::ScannerParams::radhar_three`]): typical
    /// figures, not one product's.
    pub fn default_chair() -> Self {
        let deg = f64::to_radians;
        Self {
            name: "default",
            params: ChairParams::default(),
            footprints: [
                Footprint::wheelchair(),
                Footprint::wheelchair_arm_out_left(),
            ],
            scanner_mounts: [
                ("front_left", Pose2::new(0.26, 0.29, deg(45.0))),
                ("front_right", Pose2::new(0.26, -0.29, deg(-45.0))),
                ("rear", Pose2::new(-0.73, 0.0, deg(180.0))),
            ],
            source: "typical outer dimensions and controller settings of a mid-size \
                     front-wheel-drive chair, not one product's",
        }
    }

    /// The WHILL Model CR, a rear-wheel-drive powered chair with omni-wheel casters in
    /// front.
    ///
    /// Measured (`../shared/data/chairs/whill-model-cr.yaml`, from azu-lab/AWSIM_for_WHILL
    /// `docs/VEHICLE_MODEL.md`, commit b28804885c80905cd6af2f2118bf7ff0234fc10c,
    /// Apache-2.0): the body box 0.985 m × 0.55 m centred 0.30 m ahead of the drive
    /// axle (the origin), the track 0.496 m and the top speed 1.667 m/s (6 km/h).
    /// The figures are written here so that the preset works without that folder; a
    /// test compares them with the file where it is there.
    ///
    /// Our choice, not in the source: the reverse speed, turn rate, accelerations and
    /// motor time constant (the default chair's), the arm-out region (0.40 m × 0.15 m
    /// beside the left armrest, as on the default chair, centred on the body box), and
    /// the scanners (the default chair's layout moved to this body: 4 cm inside its
    /// front corners, 2 cm inside its back). The simulated chair is a unicycle at
    /// the drive-axle midpoint: the track limits no wheel speed in it.
    pub fn whill_model_cr() -> Self {
        let deg = f64::to_radians;
        // Measured: body box [m] relative to the drive axle.
        let (length, width, centre_x) = (WHILL.body_length, WHILL.body_width, WHILL.body_centre_x);
        let (front, back, side) = (
            centre_x + length / 2.0,
            centre_x - length / 2.0,
            width / 2.0,
        );
        let body = Polygon::rectangle(back, -side, front, side).expect("a valid box");
        // Our choice: the left arm out, as on the default chair (0.40 m long, 0.12 m
        // outside the body's side), centred on the body box.
        let arm = Polygon::rectangle(centre_x - 0.2, side - 0.03, centre_x + 0.2, side + 0.12)
            .expect("a valid box");
        Self {
            name: "whill_model_cr",
            params: ChairParams {
                v_max: WHILL.top_speed,
                ..ChairParams::default()
            },
            footprints: [
                Footprint::new(vec![body.clone()]).expect("one polygon"),
                Footprint::new(vec![body, arm]).expect("two polygons"),
            ],
            scanner_mounts: [
                (
                    "front_left",
                    Pose2::new(front - 0.04, side - 0.04, deg(45.0)),
                ),
                (
                    "front_right",
                    Pose2::new(front - 0.04, -(side - 0.04), deg(-45.0)),
                ),
                ("rear", Pose2::new(back + 0.02, 0.0, deg(180.0))),
            ],
            source: "WHILL Model CR: body box, drive-axle position, track and top speed \
                     measured (azu-lab/AWSIM_for_WHILL docs/VEHICLE_MODEL.md, via \
                     ../shared/data/chairs/whill-model-cr.yaml); reverse speed, turn \
                     rate, accelerations, motor lag, arm-out region and scanner mounts \
                     our choice",
        }
    }

    /// Puts this chair into `config`: its limits, its scanners' mounts (scanners of
    /// other names are left as they are) and, for the recognition's models, its
    /// full-deflection limits (a parametric user model's and the transition prior's).
    pub fn apply(&self, config: &mut EpisodeConfig) {
        config.set_chair(self.params);
        for s in &mut config.scanners {
            if let Some((_, mount)) = self.scanner_mounts.iter().find(|(n, _)| *n == s.name) {
                s.mount = *mount;
            }
        }
    }
}

/// The WHILL Model CR's measured figures (`../shared/data/chairs/whill-model-cr.yaml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredChair {
    /// Distance between the drive wheels [m].
    pub track: f64,
    /// Drive axle to caster axle [m].
    pub wheelbase: f64,
    /// Body length [m].
    pub body_length: f64,
    /// Body width [m].
    pub body_width: f64,
    /// Body box centre ahead of the drive axle [m].
    pub body_centre_x: f64,
    /// Top speed [m/s].
    pub top_speed: f64,
}

/// The WHILL Model CR as the data file gives it (its keys, its values).
pub const WHILL: MeasuredChair = MeasuredChair {
    track: 0.496,
    wheelbase: 0.60,
    body_length: 0.985,
    body_width: 0.55,
    body_centre_x: 0.30,
    top_speed: 1.667,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_preset_is_the_default_configuration() {
        let mut c = EpisodeConfig::default();
        let before = format!("{c:?}");
        ChairPreset::named("default").unwrap().apply(&mut c);
        assert_eq!(format!("{c:?}"), before);
    }

    #[test]
    fn the_whill_footprint_is_its_measured_body_box_ahead_of_the_drive_axle() {
        let w = ChairPreset::named("whill_model_cr").unwrap();
        let b = w.footprints[0].bounds();
        let want = [-0.1925, -0.275, 0.7925, 0.275];
        for (got, want) in b.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
        // The arm out reaches beyond the body's left side only.
        let a = w.footprints[1].bounds();
        assert!(a[3] > b[3] && a[1] == b[1] && a[0] == b[0] && a[2] == b[2]);
        // Every scanner inside the body.
        for (_, m) in w.scanner_mounts {
            assert!(b[0] < m.x && m.x < b[2] && b[1] < m.y && m.y < b[3]);
        }
        let mut c = EpisodeConfig::default();
        w.apply(&mut c);
        assert_eq!(c.assist.prior.limits, [1.667, 0.6, 1.0]);
        c.validate().unwrap();
    }

    #[test]
    fn the_recognition_takes_the_limits_of_the_chair_set_in() {
        let mut c = EpisodeConfig::default();
        c.set_chair(ChairParams {
            v_max: 0.5,
            omega_max: 0.8,
            ..ChairParams::default()
        });
        assert_eq!(c.chair.v_max, 0.5);
        assert_eq!(c.assist.prior.limits, [0.5, 0.6, 0.8]);
        let crate::recognition::UserModelKind::Parametric {
            v_max, omega_max, ..
        } = c.assist.user_model.kind
        else {
            panic!("the default user model is parametric")
        };
        assert_eq!((v_max, omega_max), (0.5, 0.8));
    }

    #[test]
    fn an_unknown_preset_names_the_field_and_the_presets() {
        let e = ChairPreset::named("tank").unwrap_err();
        assert_eq!(e.path, "preset");
        assert!(e.to_string().contains("default, whill_model_cr"), "{e}");
    }
}
