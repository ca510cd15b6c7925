//! File input and output shared by every stage: atomic writes, trajectory and wrench CSV files ([`csv`]) (and, in
//! later stages, C3D, the database file and reports).

pub mod c3d;
pub mod csv;
pub mod opensim;

pub use crate::fsutil::write_atomic;

use crate::Result;
use std::path::Path;

/// Reads a trial's ground-on-body wrench by the file's kind: an OpenSim ground-reaction file (`.mot`, `.sto`; its
/// plates by their column names, or by `external_loads` when given) or a wrench CSV ([`csv::read_wrench`]).
///
/// # Errors
/// Those of the reader; `external_loads` given for a CSV.
pub fn read_wrench_file(
    path: &Path,
    options: &csv::WrenchReadOptions,
    external_loads: Option<&opensim::ExternalLoads>,
) -> Result<csv::WrenchSeries> {
    if opensim::is_storage_path(path) {
        let table = opensim::read_storage(path)?;
        let file = path.display().to_string();
        match external_loads {
            Some(loads) => opensim::grf_columns_to_wrench(&table, &file, opensim::UpAxis::Y, &loads.forces),
            None => opensim::grf_to_wrench(&table, &file, opensim::UpAxis::Y),
        }
    } else {
        if external_loads.is_some() {
            return Err(crate::Error::invalid(
                path.display().to_string(),
                "an ExternalLoads file names the columns of an OpenSim ground-reaction file (.mot), not of a CSV",
            ));
        }
        csv::read_wrench(path, options)
    }
}
