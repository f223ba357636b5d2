//! `suav config init [PATH]`: writes the documented default configuration.

use crate::io::write_atomic;
use anyhow::{Result, bail};
use clap::Subcommand;
use std::path::PathBuf;

/// Configuration subcommands.
#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Write the default configuration (the paper's setup with the SOC grid graded toward both
    /// bounds and the fuel grid toward M_FR,min) with a comment on every field.
    Init {
        /// Where to write it; `-` for standard output.
        #[arg(default_value = "suav.toml")]
        path: PathBuf,
        /// Overwrite an existing file.
        #[arg(long)]
        force: bool,
    },
}

/// Runs a configuration subcommand.
pub fn run(cmd: ConfigCommand) -> Result<()> {
    match cmd {
        ConfigCommand::Init { path, force } => {
            if path.as_os_str() == "-" {
                print!("{}", suav::config::default_toml());
                return Ok(());
            }
            if path.exists() && !force {
                bail!("{} exists; pass --force to overwrite it", path.display());
            }
            write_atomic(&path, suav::config::default_toml().as_bytes())?;
            eprintln!("wrote {}", path.display());
            Ok(())
        }
    }
}
