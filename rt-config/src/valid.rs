//! A config section that has passed its checks, as a type.
//!
//! An algorithm that can only run on valid parameters takes [`Valid<T>`]
//! instead of re-checking them with bounds of its own: the section's
//! [`Section::validate`] is the one place its bounds are written, and its
//! errors name the key.

use crate::error::{ConfigError, Validator};
use std::ops::Deref;

/// A config section with its own checks.
pub trait Section {
    /// Records the first value out of bounds, naming its key.
    fn validate(&self, v: &mut Validator);
}

/// A section `T` whose [`Section::validate`] passed; reads as `&T`.
#[derive(Debug, Clone, PartialEq)]
pub struct Valid<T>(T);

impl<T: Section> Valid<T> {
    /// Checks `section`; the error names the first key out of bounds.
    pub fn new(section: T) -> Result<Self, ConfigError> {
        let mut v = Validator::new();
        section.validate(&mut v);
        v.finish().map(|()| Self(section))
    }
}

impl<T> Valid<T> {
    /// The checked section.
    pub fn into_inner(self) -> T {
        self.0
    }
}

impl<T> Deref for Valid<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> AsRef<T> for Valid<T> {
    fn as_ref(&self) -> &T {
        &self.0
    }
}
