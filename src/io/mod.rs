//! Input and output at the edges: scenario files, sample files, CSV, VTK, plots.

pub mod plot;
pub mod sample;
pub mod scenario;
pub mod vtk;
