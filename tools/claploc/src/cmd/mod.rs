//! One module per subcommand.

pub mod attach;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod gamecontroller;
pub mod inekf;
pub mod localize;
pub mod probe;
pub mod reset;
pub mod run;
pub mod sim;
pub mod soak;
pub mod trace;
