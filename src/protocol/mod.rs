//! Study protocols written on the engine's public API.
pub mod impact;
pub mod pile;
