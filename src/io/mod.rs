//! File input and output shared by every stage: atomic writes, trajectory and wrench CSV files ([`csv`]) (and, in
//! later stages, C3D, the database file and reports).

pub mod c3d;
pub mod csv;
pub mod opensim;

pub use crate::fsutil::write_atomic;
