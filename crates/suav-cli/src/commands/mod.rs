//! One module per subcommand.

pub mod config;
pub mod params;
pub mod power;
