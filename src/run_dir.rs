//! The run folder (`sacsim_sac::run_folder`, shared with the Python package).

pub use sacsim_sac::run_folder::*;
