//! Analyses of finished runs: calibration of beta against measured final heights.

pub mod calibrate;
