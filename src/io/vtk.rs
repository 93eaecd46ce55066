//! VTK output (placeholder).
