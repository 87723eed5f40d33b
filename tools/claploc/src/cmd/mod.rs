//! One module per subcommand.

pub mod eval;
pub mod localize;
pub mod probe;
pub mod sim;
