//! Plugin parameters: parse, validate, then build.
//!
//! A plugin's params struct is declared with [`params!`](crate::params!):
//! each field once, with its `///` doc and its default, and the macro
//! writes the struct, its `Default`, its serde impls (unknown keys are
//! refused by name) and its [`ParamDocs`] for `alfd plugins` and the config
//! guide. The plugin then implements [`Params`], whose `validate` rejects
//! values the algorithm cannot use:
//!
//! ```
//! use alfd_framework::params::{Params, ParamDocs, check};
//! use alfd_framework::error::ParamError;
//!
//! alfd_framework::params! {
//!     /// Parameters of a committee.
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct CommitteeParams {
//!         /// Bootstrap models in the committee (B), at least 2.
//!         #[max = 1_000]
//!         pub bags: usize = 8,
//!         /// Measure disagreement on log-costs instead of costs.
//!         pub log_cost: bool = false,
//!     }
//! }
//! impl Params for CommitteeParams {
//!     fn validate(&self) -> Result<(), ParamError> {
//!         check::at_least("bags", self.bags, 2)
//!     }
//! }
//! let p: CommitteeParams = toml::from_str("bags = 3").unwrap();
//! assert_eq!(p, CommitteeParams { bags: 3, log_cost: false });
//! assert_eq!(CommitteeParams::DOCS[0], ("bags", "Bootstrap models in the committee (B), at least 2."));
//! let e = toml::from_str::<CommitteeParams>("bag = 3").unwrap_err();
//! assert!(e.message().contains("unknown field `bag`, expected one of `bags`, `log_cost`"), "{e}");
//! let e = toml::from_str::<CommitteeParams>("bags = \"x\"").unwrap_err();
//! assert!(e.message().starts_with("bags: invalid type"), "{e}");
//! // `#[max = N]` bounds a count: `check` refuses more before `validate` runs
//! assert_eq!(CommitteeParams::MAXIMA, [("bags", 1_000)]);
//! let e = CommitteeParams { bags: 1_000_000_000, log_cost: false }.check().unwrap_err();
//! assert_eq!((e.field.as_str(), e.value.as_str(), e.allowed.as_str()), ("bags", "1000000000", "at most 1000"));
//! ```
//!
//! Every integer parameter carries a `#[max = N]` (a test of the registry
//! sets each one far beyond its maximum and expects the key in the error),
//! so no count in a config can exhaust memory or time; the maxima are shown
//! in `alfd plugins` and the guide ([`crate::bounds`] bounds the experiment
//! table's own counts).
//!
//! A group of keys several plugins share (the candidate pool of the
//! navigation strategies, the PCA step of the density models) is a params
//! struct of its own, placed in the others with `#[flatten]`: its keys stay
//! at the top level of the plugin's TOML table, and unknown keys are still
//! refused by name. Flattened fields come first and may have their own
//! default (the other fields' defaults fill its remaining keys):
//!
//! ```
//! # use alfd_framework::params::ParamDocs;
//! alfd_framework::params! {
//!     /// Where candidates come from.
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct Pool {
//!         /// Candidates per round.
//!         pub candidates: usize = 500,
//!         /// Distinct start cells.
//!         pub starts: usize = 25,
//!     }
//! }
//! alfd_framework::params! {
//!     /// A pool strategy's parameters.
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct Strategy {
//!         #[flatten]
//!         /// The candidate pool (keys `candidates`, `starts`).
//!         pub pool: Pool = Pool { starts: 5, ..Pool::default() },
//!         /// Committee size.
//!         pub bags: usize = 10,
//!     }
//! }
//! let s: Strategy = toml::from_str("candidates = 7\nbags = 3").unwrap();
//! assert_eq!(s, Strategy { pool: Pool { candidates: 7, starts: 5 }, bags: 3 });
//! let keys: Vec<&str> = Strategy::DOCS.iter().map(|d| d.0).collect();
//! assert_eq!(keys, ["candidates", "starts", "bags"]);
//! assert_eq!(toml::to_string(&Strategy::default()).unwrap(), "candidates = 500\nstarts = 5\nbags = 10\n");
//! let e = toml::from_str::<Strategy>("startz = 3").unwrap_err();
//! assert!(e.message().contains("unknown field `startz`, expected one of `candidates`, `starts`, `bags`"), "{e}");
//! ```

use crate::error::ParamError;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The documentation of every key of a params struct, written by
/// [`params!`](crate::params!) from the fields' `///` docs and `#[max]`s.
pub trait ParamDocs {
    /// One entry per TOML key: `(key, meaning with units and allowed values)`.
    /// The registry test checks that every serialised field is documented.
    const DOCS: &'static [(&'static str, &'static str)];

    /// The declared maximum of every bounded field, `(key, maximum)`, flattened
    /// structs' included (for a list, of each element). Default: none.
    const MAXIMA: &'static [(&'static str, u64)] = &[];

    /// Refuses a field above its maximum in [`MAXIMA`](Self::MAXIMA), naming
    /// the key, the value and the maximum. Default: everything is within.
    fn check_maxima(&self) -> Result<(), ParamError> {
        Ok(())
    }
}

/// Typed, validated parameters of one plugin.
pub trait Params:
    ParamDocs + Serialize + DeserializeOwned + Default + Clone + std::fmt::Debug + Send + Sync + 'static
{
    /// Rejects values the plugin cannot work with. Default: everything is valid.
    fn validate(&self) -> Result<(), ParamError> {
        Ok(())
    }

    /// The declared maxima ([`ParamDocs::check_maxima`]), then
    /// [`validate`](Self::validate) (which may then rely on bounded counts):
    /// what the registry and the plugins' constructors call.
    fn check(&self) -> Result<(), ParamError> {
        self.check_maxima()?;
        self.validate()
    }
}

crate::params! {
    /// A plugin without parameters.
    #[derive(Debug, Clone, PartialEq)]
    pub struct NoParams {}
}

impl Params for NoParams {}

/// Declares a params struct: each field once, with its `///` doc and its
/// default (`pub name: Type = default,`), and for a count its maximum
/// (`#[max = N]` after the doc, on an integer, an `Option` or a list of
/// integers). It emits the struct, its `Default`, `Serialize` and
/// `Deserialize` (missing keys take the default; an unknown key is refused
/// by name, listing the known ones; a bad value names its key) and
/// [`ParamDocs`] from the docs and maxima. Fields marked `#[flatten]`
/// (written first) hold a params struct of their own whose keys sit at the
/// same level. The calling crate needs `serde` (for
/// `Serialize`). See the [module docs](mod@crate::params) for examples.
#[macro_export]
macro_rules! params {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                #[flatten]
                $(#[doc = $fdoc:literal])*
                $fvis:vis $ffield:ident : $fty:ty = $fdefault:expr ,
            )*
            $(
                $(#[doc = $doc:literal])*
                $(#[max = $max:expr])?
                $ovis:vis $field:ident : $ty:ty = $default:expr
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(::serde::Serialize)]
        $vis struct $name {
            $(
                $(#[doc = $fdoc])*
                #[serde(flatten)]
                $fvis $ffield: $fty,
            )*
            $(
                $(#[doc = $doc])*
                $ovis $field: $ty,
            )*
        }

        impl ::core::default::Default for $name {
            fn default() -> Self {
                Self { $($ffield: $fdefault,)* $($field: $default,)* }
            }
        }

        impl $crate::params::ParamDocs for $name {
            const DOCS: &'static [(&'static str, &'static str)] = {
                const OWN: &[(&str, &str)] = &[$((stringify!($field), concat!($($doc),*).trim_ascii())),*];
                const PARTS: &[&[(&str, &str)]] = &[$(<$fty as $crate::params::ParamDocs>::DOCS,)* OWN];
                const ALL: [(&str, &str); $crate::params::__private::parts_len(PARTS)] =
                    $crate::params::__private::parts_concat(PARTS, ("", ""));
                &ALL
            };
            const MAXIMA: &'static [(&'static str, u64)] = {
                const OWN: &[(&str, u64)] = &[$($((stringify!($field), $max as u64),)?)*];
                const PARTS: &[&[(&str, u64)]] = &[$(<$fty as $crate::params::ParamDocs>::MAXIMA,)* OWN];
                const ALL: [(&str, u64); $crate::params::__private::parts_len(PARTS)] =
                    $crate::params::__private::parts_concat(PARTS, ("", 0));
                &ALL
            };
            fn check_maxima(&self) -> ::core::result::Result<(), $crate::error::ParamError> {
                $(<$fty as $crate::params::ParamDocs>::check_maxima(&self.$ffield)?;)*
                $($($crate::params::__private::at_most(stringify!($field), &self.$field, $max as u64)?;)?)*
                Ok(())
            }
        }

        impl<'de> $crate::params::__private::serde::Deserialize<'de> for $name {
            fn deserialize<D>(deserializer: D) -> ::core::result::Result<Self, D::Error>
            where
                D: $crate::params::__private::serde::Deserializer<'de>,
            {
                #[allow(unused_mut, reason = "a struct without fields takes nothing out")]
                let mut table = $crate::params::__private::table(deserializer)?;
                $crate::params::__private::refuse_unknown(&table, <Self as $crate::params::ParamDocs>::DOCS)?;
                #[allow(unused_mut, reason = "a struct without fields is not changed")]
                let mut out = <Self as ::core::default::Default>::default();
                $(out.$ffield = $crate::params::__private::flat(&mut table, &out.$ffield)?;)*
                $($crate::params::__private::field(&mut table, stringify!($field), &mut out.$field)?;)*
                Ok(out)
            }
        }
    };
}

/// What [`params!`](crate::params!) expands to; not a public API.
#[doc(hidden)]
pub mod __private {
    pub use serde;
    use serde::de::{DeserializeOwned, Deserializer, Error};
    use serde::{Deserialize, Serialize};

    /// Total number of entries of `parts`.
    pub const fn parts_len<T>(parts: &[&[T]]) -> usize {
        let mut n = 0;
        let mut i = 0;
        while i < parts.len() {
            n += parts[i].len();
            i += 1;
        }
        n
    }

    /// The entries of `parts`, one after another (`N` = [`parts_len`];
    /// `fill` is overwritten).
    pub const fn parts_concat<T: Copy, const N: usize>(parts: &[&[T]], fill: T) -> [T; N] {
        let mut out = [fill; N];
        let (mut i, mut k) = (0, 0);
        while i < parts.len() {
            let mut j = 0;
            while j < parts[i].len() {
                out[k] = parts[i][j];
                j += 1;
                k += 1;
            }
            i += 1;
        }
        out
    }

    /// The values of a bounded field: an integer, or each of a list's or an
    /// `Option`'s.
    pub trait Count {
        /// Every integer held.
        fn counts(&self) -> Vec<u64>;
    }

    macro_rules! count_small {
        ($($t:ty),*) => {$(
            impl Count for $t {
                fn counts(&self) -> Vec<u64> {
                    vec![u64::from(*self)]
                }
            }
        )*};
    }
    count_small!(u8, u16, u32);
    impl Count for u64 {
        fn counts(&self) -> Vec<u64> {
            vec![*self]
        }
    }
    impl Count for usize {
        fn counts(&self) -> Vec<u64> {
            // usize is at most 64 bits on every supported target
            vec![u64::try_from(*self).unwrap_or(u64::MAX)]
        }
    }

    impl<T: Count> Count for Option<T> {
        fn counts(&self) -> Vec<u64> {
            self.as_ref().map_or_else(Vec::new, Count::counts)
        }
    }
    impl<T: Count> Count for Vec<T> {
        fn counts(&self) -> Vec<u64> {
            self.iter().flat_map(Count::counts).collect()
        }
    }
    impl<T: Count, const N: usize> Count for [T; N] {
        fn counts(&self) -> Vec<u64> {
            self.iter().flat_map(Count::counts).collect()
        }
    }

    /// Refuses a value of `field` above `max`, naming the field, the value
    /// and the maximum.
    pub fn at_most<T: Count>(field: &str, value: &T, max: u64) -> Result<(), crate::error::ParamError> {
        match value.counts().into_iter().find(|&v| v > max) {
            Some(v) => Err(crate::error::ParamError::new(field, v, format!("at most {max}"))),
            None => Ok(()),
        }
    }

    /// The params table.
    pub fn table<'de, D: Deserializer<'de>>(d: D) -> Result<toml::Table, D::Error> {
        toml::Table::deserialize(d)
    }

    /// Refuses a key that is not in `docs`, in serde's words.
    pub fn refuse_unknown<E: Error>(table: &toml::Table, docs: &[(&str, &str)]) -> Result<(), E> {
        let Some(key) = table.keys().find(|k| !docs.iter().any(|(d, _)| d == k)) else { return Ok(()) };
        let known: Vec<String> = docs.iter().map(|(d, _)| format!("`{d}`")).collect();
        Err(E::custom(match known.len() {
            0 => format!("unknown field `{key}`, there are no fields"),
            1 => format!("unknown field `{key}`, expected {}", known[0]),
            _ => format!("unknown field `{key}`, expected one of {}", known.join(", ")),
        }))
    }

    /// Moves `key` out of `table` into `slot`; a bad value names the key.
    pub fn field<T: DeserializeOwned, E: Error>(table: &mut toml::Table, key: &str, slot: &mut T) -> Result<(), E> {
        if let Some(v) = table.remove(key) {
            *slot = T::deserialize(v).map_err(|e| E::custom(format!("{key}: {}", e.message().trim())))?;
        }
        Ok(())
    }

    /// Moves the keys of a flattened params struct out of `table`, on top of `default`.
    pub fn flat<T, E>(table: &mut toml::Table, default: &T) -> Result<T, E>
    where
        T: super::ParamDocs + Serialize + DeserializeOwned + Clone,
        E: Error,
    {
        let given: toml::Table = T::DOCS.iter().filter_map(|(k, _)| table.remove_entry(*k)).collect();
        if given.is_empty() {
            return Ok(default.clone());
        }
        let mut all = toml::Table::try_from(default).map_err(E::custom)?;
        all.extend(given);
        T::deserialize(toml::Value::Table(all)).map_err(|e| E::custom(e.message().trim()))
    }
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
