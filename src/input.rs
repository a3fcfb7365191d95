//! Input files: reading TOML with errors that name the file, line and key at fault.
//!
//! Every user-facing file (vehicle overrides, missions, campaigns) goes through [`parse_toml`]
//! and, after deserialization, through a validation step that reports a dotted key path; this
//! module turns both kinds of failure into one [`ConfigError`] with a line number, by looking
//! the key up in a span-preserving parse of the same text.

use serde::de::DeserializeOwned;
use std::fmt;
use std::ops::Range;
use toml::de::{DeTable, DeValue};

/// Largest input file (campaign, mission, vehicle, flight) accepted, bytes: the shipped ones
/// are 1–4 kB, and a campaign's text is stored in every part file's metadata.
pub const MAX_INPUT_BYTES: usize = 1 << 20;

/// An input-file error: file, 1-based line (when known), dotted key path (when known), message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    /// File name as given by the user (or a label such as `<string>`).
    pub file: String,
    /// 1-based line of the offending key or value.
    pub line: Option<usize>,
    /// Dotted key path, e.g. `vehicle.mass_kg`.
    pub key: Option<String>,
    /// What is wrong, in one sentence fragment.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ", line {line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ", key `{key}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// A semantic validation failure: the dotted path of the field and what is wrong with it.
///
/// Validation code produces these without knowing the text; [`ConfigError::from_invalid`]
/// attaches the file and line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{path}`: {message}")]
pub struct Invalid {
    /// Dotted key path relative to the document root.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl Invalid {
    /// A failure of field `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }

    /// The same failure with `prefix.` put in front of the path (for nested sections).
    pub fn within(mut self, prefix: &str) -> Self {
        if !prefix.is_empty() {
            self.path = format!("{prefix}.{}", self.path);
        }
        self
    }
}

/// An input block that checks itself before any work: every number against its range, then
/// the relations between them. Every settings struct a user can write (vehicle, mission,
/// planner, flight and its blocks, campaign) implements it, so they are all checked one way:
/// the error's dotted path is relative to the block, [`Validate::validate_at`] puts the key of
/// the block in front of it (`replan.planner.nodes`), and [`ConfigError::from_invalid`] finds
/// that key's line in the file.
pub trait Validate {
    /// Check the block; the error names the field by its dotted path within the block.
    fn validate(&self) -> Result<(), Invalid>;

    /// Check the block found at dotted `key`; the error's path starts with `key`.
    fn validate_at(&self, key: &str) -> Result<(), Invalid> {
        self.validate().map_err(|e| e.within(key))
    }
}

/// `v` must be finite and > 0.
pub fn require_positive(path: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            path,
            format!("must be finite and > 0, got {v}"),
        ))
    }
}

/// `v` must be finite.
pub fn require_finite(path: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Invalid::new(
            path,
            format!("must be a finite number, got {v}"),
        ))
    }
}

/// `v` must lie within `lo…hi` (NaN never does).
pub fn require_within(path: &str, v: f64, lo: f64, hi: f64) -> Result<(), Invalid> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Invalid::new(
            path,
            format!("must lie within {lo}…{hi}, got {v}"),
        ))
    }
}

/// The range one numeric setting must lie in, and why: the settings of a block list theirs in
/// one table (`BOUNDS`), which their validation checks and docs/campaigns.md prints, so the
/// documented bound and the enforced one are the same numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Dotted key relative to the block's table.
    pub key: &'static str,
    /// Lowest value (excluded when `lo_open`).
    pub lo: f64,
    /// Highest value, included (∞: infinity itself is accepted; NaN never is).
    pub hi: f64,
    /// The lower end is excluded (a value that must be > lo).
    pub lo_open: bool,
    /// Why this bound, in a few words.
    pub why: &'static str,
}

impl Bound {
    /// `key` within `lo…hi`, both included.
    pub const fn closed(key: &'static str, lo: f64, hi: f64, why: &'static str) -> Self {
        Self {
            key,
            lo,
            hi,
            lo_open: false,
            why,
        }
    }

    /// `key` above `lo` (excluded) and at most `hi`.
    pub const fn above(key: &'static str, lo: f64, hi: f64, why: &'static str) -> Self {
        Self {
            key,
            lo,
            hi,
            lo_open: true,
            why,
        }
    }

    /// True when `v` lies within the bound (NaN never does).
    pub fn holds(&self, v: f64) -> bool {
        let above_lo = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        above_lo && v <= self.hi
    }

    /// The bound as the docs write it: `[lo, hi]` or `(lo, hi]`.
    pub fn interval(&self) -> String {
        let end = |x: f64| {
            if x == f64::INFINITY {
                "∞".to_string()
            } else if x == f64::NEG_INFINITY {
                "−∞".to_string()
            } else {
                format!("{x}")
            }
        };
        let open = if self.lo_open { "(" } else { "[" };
        format!("{open}{}, {}]", end(self.lo), end(self.hi))
    }

    /// `v` must lie within the bound; the error names the key.
    pub fn check(&self, v: f64) -> Result<(), Invalid> {
        if self.holds(v) {
            Ok(())
        } else {
            Err(Invalid::new(
                self.key,
                format!(
                    "must lie within {} ({}), got {v}",
                    self.interval(),
                    self.why
                ),
            ))
        }
    }
}

/// Declare a settings struct's bounds once, field by field: `bounded_settings!(Type {
/// field: closed(lo, hi, "why"), other: above(lo, hi, "why") })` gives `Type::BOUNDS` (the
/// table docs/campaigns.md prints), `Type::bounded` (each field with its value, keyed by its
/// name) and its [`Validate`] (every field against its bound), so a key is written once.
macro_rules! bounded_settings {
    ($ty:ty { $($field:ident : $kind:ident($lo:expr, $hi:expr, $why:expr)),* $(,)? }) => {
        impl $ty {
            /// The range of every setting (docs/campaigns.md prints them).
            pub const BOUNDS: &'static [$crate::input::Bound] = &[
                $($crate::input::Bound::$kind(stringify!($field), $lo, $hi, $why)),*
            ];

            /// Each bounded setting with its value, keyed as in [`Self::BOUNDS`].
            pub fn bounded(&self) -> Vec<(&'static str, f64)> {
                vec![$((stringify!($field), self.$field)),*]
            }
        }

        impl $crate::input::Validate for $ty {
            /// Check every setting against its bound; the error names the field.
            fn validate(&self) -> Result<(), $crate::input::Invalid> {
                $crate::input::check_bounds(Self::BOUNDS, &self.bounded())
            }
        }
    };
}
pub(crate) use bounded_settings;

/// Check each `(key, value)` against the bound of that key in `table`; a key the table does not
/// hold is a programming error, reported as such rather than passed.
pub fn check_bounds(table: &[Bound], values: &[(&'static str, f64)]) -> Result<(), Invalid> {
    for (key, v) in values {
        match table.iter().find(|b| b.key == *key) {
            Some(b) => b.check(*v)?,
            None => return Err(Invalid::new(*key, "has no bound in its block's table")),
        }
    }
    Ok(())
}

/// A J_GPM2 target point (altitude m, longitude and latitude deg): within the atmosphere the
/// models cover, and away from the poles, where the spherical states are singular.
pub fn validate_target(
    altitude_m: f64,
    longitude_deg: f64,
    latitude_deg: f64,
) -> Result<(), Invalid> {
    require_within("altitude_m", altitude_m, 0.0, 200_000.0)?;
    require_within("longitude_deg", longitude_deg, -360.0, 360.0)?;
    require_within("latitude_deg", latitude_deg, -85.0, 85.0)
}

/// `v` must be finite and ≥ 0; the error names `path`.
pub fn require_nonnegative(path: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            path,
            format!("must be finite and ≥ 0, got {v}"),
        ))
    }
}

impl ConfigError {
    /// Attach file and line to a validation failure by locating its key in `text`.
    pub fn from_invalid(file: &str, text: &str, invalid: Invalid) -> Self {
        let line = locate_key(text, &invalid.path).map(|off| line_of(text, off));
        Self {
            file: file.to_string(),
            line,
            key: Some(invalid.path),
            message: invalid.message,
        }
    }
}

/// Deserialize `text` (the contents of `file`) into `T`, with errors naming line and key.
pub fn parse_toml<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, ConfigError> {
    if text.len() > MAX_INPUT_BYTES {
        return Err(ConfigError {
            file: file.to_string(),
            line: None,
            key: None,
            message: format!(
                "{} bytes: an input file may hold at most {MAX_INPUT_BYTES} (its text is copied into every result part)",
                text.len()
            ),
        });
    }
    toml::from_str::<T>(text).map_err(|e| {
        let span = e.span();
        let line = span.as_ref().map(|s| line_of(text, s.start));
        let key = span.and_then(|s| key_at(text, s));
        ConfigError {
            file: file.to_string(),
            line,
            key,
            message: e.message().trim().to_string(),
        }
    })
}

/// 1-based line number of byte offset `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Byte offset of the key at dotted `path` in `text`, if present. Array elements are
/// addressed by their index (`dispersions.3.sigma`).
pub fn locate_key(text: &str, path: &str) -> Option<usize> {
    let root = DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let parts: Vec<&str> = path.split('.').collect();
    let mut best = None;
    let mut i = 0;
    while i < parts.len() {
        let (k, v) = table
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == parts[i])?;
        best = Some(k.span().start);
        i += 1;
        let mut value = v.get_ref();
        // Descend through arrays by numeric index.
        while let DeValue::Array(items) = value {
            let idx: usize = match parts.get(i).and_then(|p| p.parse().ok()) {
                Some(idx) => idx,
                None => return best,
            };
            let item = items.get(idx)?;
            best = Some(item.span().start);
            value = item.get_ref();
            i += 1;
        }
        match value {
            DeValue::Table(t) => table = t,
            _ => return best,
        }
    }
    best
}

/// Dotted path of the innermost key whose key or value span contains `span.start`.
fn key_at(text: &str, span: Range<usize>) -> Option<String> {
    let root = DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    walk(root.get_ref(), span.start, &mut path).then(|| path.join("."))
}

fn walk(table: &DeTable<'_>, at: usize, path: &mut Vec<String>) -> bool {
    for (k, v) in table.iter() {
        let ks = k.span();
        let vs = v.span();
        let in_key = ks.start <= at && at < ks.end.max(ks.start + 1);
        let in_value = vs.start <= at && at < vs.end.max(vs.start + 1);
        if in_key || in_value {
            path.push(k.get_ref().to_string());
            if in_value {
                descend(v.get_ref(), at, path);
            }
            return true;
        }
    }
    // Table headers (`[a.b]`) give values whose spans may not cover their keys; search deeper.
    for (k, v) in table.iter() {
        if let DeValue::Table(t) = v.get_ref() {
            path.push(k.get_ref().to_string());
            if walk(t, at, path) {
                return true;
            }
            path.pop();
        }
    }
    false
}

fn descend(value: &DeValue<'_>, at: usize, path: &mut Vec<String>) {
    match value {
        DeValue::Table(t) => {
            walk(t, at, path);
        }
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let s = item.span();
                if s.start <= at && at < s.end {
                    path.push(i.to_string());
                    descend(item.get_ref(), at, path);
                    return;
                }
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"x\"\n\n[vehicle]\nmass_kg = 1.0\n\n[vehicle.aero]\ncl0 = 2.0\n\n[[runs]]\nsigma = 1\n[[runs]]\nsigma = 2\n";

    #[test]
    fn locates_nested_keys_and_array_elements() {
        assert_eq!(
            locate_key(DOC, "vehicle.mass_kg").map(|o| line_of(DOC, o)),
            Some(4)
        );
        assert_eq!(
            locate_key(DOC, "vehicle.aero.cl0").map(|o| line_of(DOC, o)),
            Some(7)
        );
        assert_eq!(
            locate_key(DOC, "runs.1.sigma").map(|o| line_of(DOC, o)),
            Some(12)
        );
        assert_eq!(
            locate_key(DOC, "vehicle.nothing").map(|o| line_of(DOC, o)),
            None
        );
    }

    #[test]
    fn finds_key_under_an_offset() {
        let off = DOC.find("2.0").unwrap();
        assert_eq!(
            key_at(DOC, off..off + 3).as_deref(),
            Some("vehicle.aero.cl0")
        );
    }
}
