//! Data-parallel kernels on the CPU or the GPU, picked by one [`Backend`] value.
//!
//! Every kernel has one public entry point that takes a `&Backend`, checks shapes and values, and returns the
//! same result on either backend (exactly, for the kernels here). Each GPU kernel is a WGSL file in `shaders/`
//! with a CPU twin of the same name in `src/compute/cpu/`, using the same buffer layout.
//!
//! Without the `gpu` cargo feature the [`Backend::Gpu`] variant still exists, but it cannot be constructed:
//! [`Backend::gpu`] returns [`Error::GpuNotCompiled`] and [`Backend::auto`] picks the CPU.
//!
//! Software GPU adapters (Mesa's llvmpipe, which runs Vulkan compute shaders on the CPU) are accepted on
//! purpose: that is how CI exercises the GPU path on machines without a GPU. [`GpuContext::is_software`] tells
//! them apart.

mod cpu;
mod criteria;
pub mod elastic;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(not(feature = "gpu"))]
#[path = "gpu_disabled.rs"]
pub mod gpu;
mod row_reduce;
mod self_check;

pub(crate) use criteria::check_inputs as check_criteria_inputs;
pub use criteria::{
    BestRepetition, BestRepetitions, CriteriaBlocks, MotionCriteria, best_repetitions, criteria_counts,
    criteria_from_counts, motion_criteria,
};
pub use gpu::GpuContext;
pub use row_reduce::{RowReduction, row_reduce};
pub use self_check::{SelfCheck, self_check};

use crate::{Error, Result};
use std::sync::Arc;

/// The number of threads dynid's CPU work uses (`std::thread::available_parallelism`, read once per process: on
/// Linux each call of it reads the cgroup quota files, ~40 µs).
pub fn available_threads() -> usize {
    cpu::available_threads()
}

/// Name of the environment variable read by [`Backend::auto`]: `cpu`, `gpu` or `auto`.
pub const BACKEND_ENV: &str = "DYNID_BACKEND";

/// Where kernels run. Cheap to clone: the GPU variant shares one device.
#[derive(Clone, Debug)]
pub enum Backend {
    /// Native code on the CPU, multi-threaded over all available cores.
    Cpu,
    /// A wgpu device (a real GPU or a software adapter such as llvmpipe).
    Gpu(Arc<GpuContext>),
}

impl Backend {
    /// The CPU backend.
    pub fn cpu() -> Self {
        Backend::Cpu
    }

    /// A new GPU backend on the best adapter wgpu finds (high-performance preference; software adapters
    /// accepted).
    ///
    /// # Errors
    /// [`Error::GpuNotCompiled`] without the `gpu` feature; [`Error::NoGpuAdapter`] when no adapter can be found
    /// or opened.
    pub fn gpu() -> Result<Self> {
        Ok(Backend::Gpu(Arc::new(GpuContext::new()?)))
    }

    /// The backend named by the `DYNID_BACKEND` environment variable ([`BACKEND_ENV`]); see [`Backend::choose`].
    ///
    /// # Errors
    /// As [`Backend::choose`]; also [`Error::InvalidInput`] when the variable is not valid Unicode.
    pub fn auto() -> Result<Self> {
        match std::env::var(BACKEND_ENV) {
            Ok(value) => Self::choose(Some(&value)),
            Err(std::env::VarError::NotPresent) => Self::choose(None),
            Err(std::env::VarError::NotUnicode(value)) => {
                Err(Error::invalid(BACKEND_ENV, format!("{value:?} is not valid Unicode; expected auto, cpu or gpu")))
            }
        }
    }

    /// The decision [`Backend::auto`] makes for a given value of `DYNID_BACKEND` (a pure function, for tests).
    ///
    /// - `None`, `""` or `"auto"`: the GPU when an adapter can be opened, otherwise the CPU (the reason is logged
    ///   with `log::warn!`, or `log::info!` when dynid was built without the `gpu` feature).
    /// - `"cpu"`: the CPU.
    /// - `"gpu"`: the GPU, or the error of [`Backend::gpu`] (no silent fallback when a GPU is demanded).
    ///
    /// Values are trimmed and compared case-insensitively.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming `DYNID_BACKEND` for any other value; the errors of [`Backend::gpu`] for
    /// `"gpu"`.
    pub fn choose(env_value: Option<&str>) -> Result<Self> {
        let value = env_value.map(|v| v.trim().to_ascii_lowercase());
        match value.as_deref() {
            None | Some("") | Some("auto") => Ok(Self::detect()),
            Some("cpu") => Ok(Backend::Cpu),
            Some("gpu") => Self::gpu(),
            Some(_) => Err(Error::invalid(
                BACKEND_ENV,
                format!("unknown value {:?}; expected auto, cpu or gpu", env_value.unwrap_or_default()),
            )),
        }
    }

    /// The backend for a command-line name: `"auto"` (as [`Backend::auto`], so `DYNID_BACKEND` still applies),
    /// `"cpu"` or `"gpu"` (case-insensitive).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for any other name; the errors of [`Backend::auto`] / [`Backend::gpu`].
    pub fn from_name(name: &str) -> Result<Self> {
        match name.trim().to_ascii_lowercase().as_str() {
            "auto" => Self::auto(),
            "cpu" => Ok(Backend::Cpu),
            "gpu" => Self::gpu(),
            _ => Err(Error::invalid("backend name", format!("unknown backend {name:?}; expected auto, cpu or gpu"))),
        }
    }

    /// `"cpu"` or `"gpu"`.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu(_) => "gpu",
        }
    }

    /// One line for logs: `cpu: 8 threads`, or `gpu: <adapter> (<device type>) via <API>, driver <driver> …`.
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu => format!("cpu: {} threads", cpu::available_threads()),
            Backend::Gpu(ctx) => format!("gpu: {}", ctx.describe()),
        }
    }

    /// The GPU when one can be opened, else the CPU, logging why.
    fn detect() -> Self {
        match Self::gpu() {
            Ok(backend) => {
                log::info!("using {}", backend.describe());
                backend
            }
            Err(Error::GpuNotCompiled) => {
                log::info!("dynid was built without the `gpu` feature; using the CPU backend");
                Backend::Cpu
            }
            Err(error) => {
                log::warn!("no GPU backend ({error}); using the CPU backend");
                Backend::Cpu
            }
        }
    }
}
