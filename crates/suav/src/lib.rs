//! # suav: the fuel-cell/battery hybrid small UAV
//!
//! Component models, parameters and missions of Zhang, Kolmanovsky and Amini (2021),
//! "Stochastic Drift Counteraction Optimal Control of Fuel Cell-Powered Small Unmanned Aerial
//! Vehicle", Section 2 and Table 3, with the readings of the paper's misprints documented where
//! they are made.
