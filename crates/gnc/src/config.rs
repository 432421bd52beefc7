//! Validation of user-supplied settings and scenario fields.
//!
//! A scenario runner checks its parameters with [`check`] and returns [`InvalidField`] naming
//! the dotted key (relative to the scenario's table), the value found and what is accepted; the
//! CLI turns that into one line with file, line and column.
//!
//! ```
//! use gnc::config::check;
//! assert!(check(2.0 > 0.0, "sensors.rate_hz", 2.0, "a number > 0").is_ok());
//! let e = check(-1.0 > 0.0, "sensors.rate_hz", -1.0, "a number > 0").unwrap_err();
//! assert_eq!(e.key, "sensors.rate_hz");
//! ```

use std::fmt::Display;

/// A field whose value is out of range or inconsistent.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{key}` = {value}: expected {accepted}")]
pub struct InvalidField {
    /// Dotted key path, e.g. `sensors.gps.sigma_m`.
    pub key: String,
    /// The offending value, as text.
    pub value: String,
    /// What is accepted, e.g. `a number in (0, 1]`.
    pub accepted: String,
}

impl InvalidField {
    /// A new error.
    pub fn new(key: impl Into<String>, value: impl Display, accepted: impl Into<String>) -> Self {
        Self { key: key.into(), value: value.to_string(), accepted: accepted.into() }
    }
    /// Prefix the key with a parent table name (`parent.key`).
    #[must_use]
    pub fn within(mut self, parent: &str) -> Self {
        self.key = format!("{parent}.{}", self.key);
        self
    }
}

/// `Ok(())` if `ok`, else an [`InvalidField`].
///
/// # Errors
/// When `ok` is false.
pub fn check(ok: bool, key: &str, value: impl Display, accepted: &str) -> Result<(), InvalidField> {
    if ok { Ok(()) } else { Err(InvalidField::new(key, value, accepted)) }
}
