//! Code the integration tests share beside the library's helpers (each
//! test uses part of it).
#![allow(dead_code)]

pub mod robot;
