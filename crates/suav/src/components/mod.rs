//! Component models of the hybrid sUAV (paper Section 2), one file per component.
//!
//! All functions take SI or the paper's units as their argument names say, return plain `f64`
//! where the result always exists, and a `Result<_, Limit>` where a demand may be impossible
//! (negative discriminant, current or power limit, non-positive speed): never a NaN.

pub mod aerodynamics;
pub mod atmosphere;
pub mod battery;
pub mod fuel_cell;
pub mod hydrogen;
mod limit;
pub mod motor;
pub mod powertrain;
pub mod propeller;

pub use limit::Limit;
