//! Plugin parameters: parse, validate, then build.
//!
//! A plugin's params struct derives `Serialize`, `Deserialize` (with
//! `#[serde(default, deny_unknown_fields)]`) and `Default`, and implements
//! [`Params`]: its `validate` rejects values the algorithm cannot use, and
//! `DOCS` describes every field for `alfd plugins` and the config guide.
//! The `Default` impl is the one place each default lives.

use crate::error::ParamError;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Typed, validated parameters of one plugin.
pub trait Params: Serialize + DeserializeOwned + Default + Clone + std::fmt::Debug + Send + Sync + 'static {
    /// One line per field: `(field, meaning with units and allowed values)`.
    /// The registry test checks that every serialised field is documented.
    const DOCS: &'static [(&'static str, &'static str)];

    /// Rejects values the plugin cannot work with. Default: everything is valid.
    fn validate(&self) -> Result<(), ParamError> {
        Ok(())
    }
}

/// A plugin without parameters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

impl Params for NoParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[];
}

/// Small validation helpers; each returns a [`ParamError`] naming `field`.
/// They are written so that NaN fails every numeric check.
pub mod check {
    use super::ParamError;

    /// `value >= min` for counts.
    pub fn at_least(field: &str, value: usize, min: usize) -> Result<(), ParamError> {
        if value >= min { Ok(()) } else { Err(ParamError::new(field, value, format!("at least {min}"))) }
    }

    /// `min <= value <= max` for counts.
    pub fn count_in(field: &str, value: usize, min: usize, max: usize) -> Result<(), ParamError> {
        if (min..=max).contains(&value) {
            Ok(())
        } else {
            Err(ParamError::new(field, value, format!("between {min} and {max}")))
        }
    }

    /// `value > 0` and finite.
    pub fn positive(field: &str, value: f64) -> Result<(), ParamError> {
        if value > 0.0 && value.is_finite() {
            Ok(())
        } else {
            Err(ParamError::new(field, value, "a finite number > 0"))
        }
    }

    /// `value >= 0` and finite.
    pub fn non_negative(field: &str, value: f64) -> Result<(), ParamError> {
        if value >= 0.0 && value.is_finite() {
            Ok(())
        } else {
            Err(ParamError::new(field, value, "a finite number >= 0"))
        }
    }

    /// `lo <= value <= hi`.
    pub fn in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
        if value >= lo && value <= hi { Ok(()) } else { Err(ParamError::new(field, value, format!("in [{lo}, {hi}]"))) }
    }

    /// `lo < value <= hi`.
    pub fn in_half_open(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
        if value > lo && value <= hi { Ok(()) } else { Err(ParamError::new(field, value, format!("in ({lo}, {hi}]"))) }
    }

    /// `value` is one of `allowed`.
    pub fn one_of(field: &str, value: &str, allowed: &[&str]) -> Result<(), ParamError> {
        if allowed.contains(&value) {
            Ok(())
        } else {
            Err(ParamError::new(field, format!("\"{value}\""), format!("one of {}", allowed.join(", "))))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::check::*;

    #[test]
    fn numeric_checks_reject_nan() {
        assert!(positive("x", f64::NAN).is_err());
        assert!(non_negative("x", f64::NAN).is_err());
        assert!(in_range("x", f64::NAN, 0.0, 1.0).is_err());
        assert!(in_half_open("x", f64::NAN, 0.0, 1.0).is_err());
    }

    #[test]
    fn checks_name_field_and_bound() {
        let e = at_least("n_models", 1, 2).unwrap_err();
        assert_eq!(e.field, "n_models");
        assert_eq!(e.value, "1");
        assert_eq!(e.allowed, "at least 2");
        assert!(in_half_open("f", 0.0, 0.0, 1.0).is_err());
        assert!(in_half_open("f", 1.0, 0.0, 1.0).is_ok());
        assert!(one_of("m", "sum", &["sum", "max"]).is_ok());
        assert!(one_of("m", "avg", &["sum", "max"]).is_err());
    }
}
