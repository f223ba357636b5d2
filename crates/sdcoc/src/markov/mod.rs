//! Finite Markov chains for the operating variables (paper Section 3.3, eqs. 34-35).

mod transition;

pub use transition::TransitionMatrix;
