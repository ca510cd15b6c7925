//! The subcommands' implementations, one module per group; `main.rs` parses and dispatches.

pub mod batch;
pub mod c3d;
pub mod demo;
pub mod imu;
pub mod pipeline;
pub mod recognition;

/// Loads `spec` (a URDF path or `builtin:…`) and checks it is the model `db` was built for (when the database
/// records one): a regressor recomputed on another model would be silently wrong.
pub fn database_model(
    db: &dynid::recognition::database::Database,
    spec: &str,
    floating_base: bool,
) -> anyhow::Result<dynid::model::Model> {
    let model = dynid::model::Model::load(spec, &dynid::model::UrdfOptions { floating_base, ..Default::default() })?;
    if let Some(info) = db.model()
        && info.fingerprint != dynid::model::fingerprint(&model)
    {
        anyhow::bail!(
            "--model {spec} is not the model the database was built for ({}, fingerprint {} vs {})",
            info.name,
            info.fingerprint,
            dynid::model::fingerprint(&model)
        );
    }
    Ok(model)
}

/// The measured and the reconstructed wrench of an identification (report Figure 22), on the samples the
/// identification saw: `trial` through the same zero-phase filter as `options`, the filter's spoilt ends dropped,
/// and `YB1 ΦB` with the identified values on that trajectory.
pub fn wrench_comparison(
    model: &dynid::model::Model,
    trial: &dynid::dynamics::trial::Trial,
    options: &dynid::dynamics::trial::TrialOptions,
    id: &dynid::dynamics::identify::Identification,
) -> anyhow::Result<(dynid::io::csv::WrenchSeries, dynid::io::csv::WrenchSeries)> {
    let filtered = dynid::dynamics::trial::prepare(model, trial, options.filter)?;
    let measured = dynid::io::csv::WrenchSeries {
        time: filtered.trajectory.time.clone(),
        values: filtered.wrench.as_slice().chunks_exact(6).map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]]).collect(),
    };
    let predicted = dynid::dynamics::trial::predict_wrench(
        model,
        &filtered.trajectory,
        &id.base_columns,
        &id.base_values,
        &options.gravity,
    )?;
    Ok((measured, predicted))
}
