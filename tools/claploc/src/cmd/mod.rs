//! One module per subcommand.

pub mod attach;
pub mod calibrate;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod gamecontroller;
pub mod inekf;
pub mod layouts;
pub mod localize;
pub mod probe;
pub mod reset;
pub mod ros2;
pub mod run;
pub mod sim;
pub mod soak;
pub mod trace;
pub mod view;

/// A subcommand's arguments parsed from `argv` (its name first) as the
/// command line parses them, for the subcommands' tests.
#[cfg(test)]
pub(crate) fn parse_args<A: clap::Args>(argv: &[&str]) -> Result<A, clap::Error> {
    #[derive(clap::Parser)]
    struct Cli<A: clap::Args> {
        #[command(flatten)]
        args: A,
    }
    <Cli<A> as clap::Parser>::try_parse_from(argv).map(|c| c.args)
}
