//! Rotations as plain 3x3 arrays: claploc-geometry's one SO(3) module, in its
//! array form.

pub use claploc_geometry::so3::array::*;
