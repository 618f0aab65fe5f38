//! One module per subcommand.

pub mod bench;
pub mod bench_policy;
pub mod bout;
pub mod convert;
pub mod crosscheck;
pub mod inspect;
pub mod physics;
pub mod report;
pub mod synth;
pub mod train;
