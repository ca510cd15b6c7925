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
