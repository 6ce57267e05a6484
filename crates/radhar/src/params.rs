//! The one error of a parameter out of its range, and the checks that make it.
//!
//! Every parameter struct checks itself with these (`validate`), naming each field by
//! its own name; a struct that holds another prefixes the inner error with the field
//! it sits in ([`ParamError::within`]), so that an episode's configuration reports
//! `chair.v_max: -1 must be > 0`, a path a user can find in the file they wrote.
//!
//! ```
//! use radhar::params::{positive, ParamError};
//! let e: ParamError = positive("v_max", -1.0).unwrap_err().within("chair");
//! assert_eq!(e.path, "chair.v_max");
//! assert_eq!(e.to_string(), "chair.v_max: -1 must be finite and > 0");
//! ```

use std::fmt::Display;

/// A parameter out of its range: where it is, what it was and what is allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {value} {allowed}")]
pub struct ParamError {
    /// Its path in the configuration, fields joined by `.`, list items as `[k]`
    /// (`scanners[1].fov`).
    pub path: String,
    /// Its value, as written (`-1`, `NaN`, `inf`).
    pub value: String,
    /// What it must be, with the unit (`must be in [0, 1] m`).
    pub allowed: String,
}

impl ParamError {
    /// The parameter at `path` with `value`, which `allowed` says how to fix.
    pub fn new(path: impl Into<String>, value: impl Display, allowed: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// The same error seen from the struct that holds this one in its field `field`
    /// (`limiter` + `decel` = `limiter.decel`; `scanners[2]` + `fov` =
    /// `scanners[2].fov`).
    #[must_use]
    pub fn within(mut self, field: &str) -> Self {
        self.path = if self.path.is_empty() {
            field.into()
        } else if self.path.starts_with('[') {
            format!("{field}{}", self.path)
        } else {
            format!("{field}.{}", self.path)
        };
        self
    }
}

/// A result whose error is a [`ParamError`].
pub type Checked = Result<(), ParamError>;

/// `ok`, or the error of `path` at `value`, allowed `allowed`.
pub fn check(ok: bool, path: &str, value: impl Display, allowed: &str) -> Checked {
    if ok {
        Ok(())
    } else {
        Err(ParamError::new(path, value, allowed))
    }
}

/// Finite and > 0.
pub fn positive(path: &str, v: f64) -> Checked {
    check(v.is_finite() && v > 0.0, path, v, "must be finite and > 0")
}

/// Finite and ≥ 0.
pub fn non_negative(path: &str, v: f64) -> Checked {
    check(v.is_finite() && v >= 0.0, path, v, "must be finite and ≥ 0")
}

/// In [lo, hi] (so finite); `unit` follows the interval in the message.
pub fn within(path: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Checked {
    let allowed = format!("must be in [{lo}, {hi}]{}{unit}", sep(unit));
    check(v >= lo && v <= hi, path, v, &allowed)
}

/// In (0, hi]: positive and at most `hi`.
pub fn up_to(path: &str, v: f64, hi: f64, unit: &str) -> Checked {
    let allowed = format!("must be in (0, {hi}]{}{unit}", sep(unit));
    check(v > 0.0 && v <= hi, path, v, &allowed)
}

fn sep(unit: &str) -> &'static str {
    if unit.is_empty() {
        ""
    } else {
        " "
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_compose_and_messages_name_value_and_range() {
        let e = within("fov", f64::NAN, 0.0, 6.3, "rad")
            .unwrap_err()
            .within("[1]")
            .within("scanners");
        assert_eq!(e.path, "scanners[1].fov");
        assert_eq!(
            e.to_string(),
            "scanners[1].fov: NaN must be in [0, 6.3] rad"
        );
        assert!(up_to("x", 0.0, 1.0, "").is_err());
        assert!(up_to("x", 1.0, 1.0, "").is_ok());
        assert!(positive("x", f64::INFINITY).is_err());
        assert!(non_negative("x", 0.0).is_ok());
    }
}
