//! Analyses of finished runs: calibration of beta against measured final heights, and its
//! adaptive refinement.

pub mod calibrate;
pub mod posterior;
pub mod refine;
