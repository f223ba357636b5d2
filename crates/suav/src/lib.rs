//! # suav: the fuel-cell/battery hybrid small UAV
//!
//! Component models, parameters and missions of Zhang, Kolmanovsky and Amini (2021),
//! "Stochastic Drift Counteraction Optimal Control of Fuel Cell-Powered Small Unmanned Aerial
//! Vehicle", Section 2 and Table 3, with the readings of the paper's misprints documented where
//! they are made (following the project's paper notes).
//!
//! ```
//! use suav::components::fuel_cell::max_load_power_w;
//! let p = suav::params::SuavParams::default();
//! // Section 3.1: the stack delivers at most 795 W in level flight.
//! assert!((max_load_power_w(&p.fuel_cell, 0.0) - 795.0).abs() < 1.0);
//! ```

pub mod accuracy;
pub mod clairvoyant;
pub mod compare;
pub mod components;
pub mod config;
pub mod derived;
pub mod error;
pub mod experiment;
pub mod export;
pub mod grid;
pub mod hybrid;
pub mod limits;
pub mod matfile;
pub mod mission;
pub mod output;
pub mod params;
pub mod problem;
pub mod protocol;
pub mod refinement;
pub mod robustness;
pub mod settings;
pub mod sizing;
pub mod solution_dir;
pub mod strategies;
pub mod sweep;
pub mod text;

pub use config::Config;
pub use error::{Error, Result};

/// Version of the solution folder's layout (`solve.json` `folder_format`; the binary
/// `solution.sdcoc` has its own, `sdcoc::io::FORMAT_VERSION`):
/// - 1: folders written before the key existed (read as they are: nothing they hold changed
///   meaning);
/// - 2: `solve.json` `mission` records the sources, segments, the samples' SHA-256 and the
///   thin-chain notes; `chain.json` may hold `row_transitions` and its generator the sources;
/// - 3: every output folder has a `manifest.json` listing each file with its size and SHA-256
///   (written last, required and checked by every reader), and a solution's manifest and
///   `solve.json` carry its [`output::Fingerprint`] and whether it is verified.
///
/// A folder of a later format is refused ("written by a newer suav"), one of an earlier format
/// too ("written by an older suav": solve again).
pub const SOLUTION_FOLDER_FORMAT: u32 = 3;
