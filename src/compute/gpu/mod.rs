//! The wgpu backend: device discovery, limits, error mapping, and the plumbing every kernel uses (pipelines
//! from WGSL, checked buffers, dispatch, readback, row chunking).
//!
//! ## Adapter choice
//! [`GpuContext::new`] asks wgpu for a high-performance adapter without forcing the fallback adapter, and
//! accepts whatever comes back, software adapters included: on a machine without a GPU, Mesa's llvmpipe
//! (package `mesa-vulkan-drivers`) runs the kernels on the CPU through Vulkan, which is how CI tests this path.
//! wgpu's own environment variables apply (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`, …).
//!
//! ## Limits
//! The device is opened with the adapter's own limits (never assumed defaults), and every buffer size is
//! checked against them before allocation. Large `[rows][cols]` inputs are processed in row chunks
//! (`chunks::RowChunks`) so that each binding stays within [`GpuContext::max_chunk_bytes`].
//!
//! ## Errors
//! Each operation runs inside wgpu error scopes (out-of-memory, validation, internal); a captured error
//! becomes [`Error::Gpu`] with the operation (which names the sizes involved) and wgpu's message. Errors
//! outside any scope are logged by an uncaptured-error handler instead of panicking, and a lost device is
//! logged and makes every later operation fail with [`Error::Gpu`].

pub(crate) mod chunks;
pub(crate) mod criteria;
pub(crate) mod elastic;
pub mod ik;
pub(crate) mod row_reduce;

use crate::{Error, Result};
use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex, PoisonError, mpsc};

/// An opened wgpu device with its adapter's description and limits. Clones share the device, the queue and
/// the compiled pipelines.
#[derive(Clone)]
pub struct GpuContext {
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    device: wgpu::Device,
    queue: wgpu::Queue,
    software: bool,
    chunk_override: Option<u64>,
    /// Why the device was lost, once it has been.
    lost: Arc<Mutex<Option<String>>>,
    /// Compiled pipelines by kernel name.
    kernels: Arc<Mutex<HashMap<&'static str, Arc<Kernel>>>>,
}

/// A WGSL kernel as compiled into the binary, with the resources its source declares.
pub(crate) struct KernelSource {
    /// Name used for labels, the pipeline cache and error messages (the shader file's stem).
    pub name: &'static str,
    /// WGSL text, `include_str!` of `shaders/<name>.wgsl`.
    pub wgsl: &'static str,
    pub entry_point: &'static str,
    /// `@workgroup_size(x)` of the entry point (1-D).
    pub workgroup_size: u32,
    /// Bytes of `var<workgroup>` storage the entry point declares.
    pub workgroup_storage_bytes: u32,
}

/// A compiled compute pipeline and the layout of its bind group 0 (derived from the shader).
pub(crate) struct Kernel {
    name: &'static str,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.info.name)
            .field("backend", &self.info.backend)
            .field("software", &self.software)
            .field("max_chunk_bytes", &self.max_chunk_bytes())
            .finish_non_exhaustive()
    }
}

impl GpuContext {
    /// Opens the best adapter wgpu finds (see the module docs) with that adapter's limits.
    ///
    /// # Errors
    /// [`Error::NoGpuAdapter`] when no adapter is found or its device cannot be opened.
    pub fn new() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| Error::NoGpuAdapter { reason: e.to_string() })?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("dynid"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| Error::NoGpuAdapter {
                reason: format!("adapter {:?} ({}) cannot open a device: {e}", info.name, info.backend),
            })?;

        let lost = Arc::new(Mutex::new(None));
        let lost_in_callback = Arc::clone(&lost);
        device.set_device_lost_callback(move |reason, message| match reason {
            // Dropping the last handle destroys the device on purpose.
            wgpu::DeviceLostReason::Destroyed => log::debug!("wgpu device destroyed: {message}"),
            wgpu::DeviceLostReason::Unknown => {
                log::error!("wgpu device lost: {message}");
                *lost_in_callback.lock().unwrap_or_else(PoisonError::into_inner) = Some(message);
            }
        });
        device.on_uncaptured_error(Arc::new(|error| log::error!("uncaptured wgpu error: {error}")));

        let software = info.device_type == wgpu::DeviceType::Cpu;
        let ctx =
            GpuContext { info, limits, device, queue, software, chunk_override: None, lost, kernels: Arc::default() };
        log::debug!("opened {}", ctx.describe());
        Ok(ctx)
    }

    /// One line: adapter, device type, API, driver, whether it is a software adapter, and the chunk size.
    pub fn describe(&self) -> String {
        let i = &self.info;
        format!(
            "{} via {} ({:?} device{}), driver {} {}; max storage binding {} B, max buffer {} B, chunk {} B",
            i.name,
            i.backend,
            i.device_type,
            if self.software { ", software adapter" } else { "" },
            i.driver,
            i.driver_info,
            self.limits.max_storage_buffer_binding_size,
            self.limits.max_buffer_size,
            self.max_chunk_bytes(),
        )
    }

    /// wgpu's description of the adapter.
    pub fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The limits the device was opened with (the adapter's own).
    pub fn limits(&self) -> &wgpu::Limits {
        &self.limits
    }

    /// Whether the adapter is a software implementation running on the CPU (for example llvmpipe).
    pub fn is_software(&self) -> bool {
        self.software
    }

    /// The largest buffer binding a kernel uses, in bytes: the minimum of the adapter's
    /// `max_storage_buffer_binding_size` and `max_buffer_size`, the override set by
    /// [`GpuContext::with_max_chunk_bytes`], and 4 GiB − 4 (WGSL indexes with u32), rounded down to a multiple
    /// of 4. Buffers are always bound whole at offset 0, so no offset alignment applies.
    pub fn max_chunk_bytes(&self) -> u64 {
        let limit = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
            .min(self.chunk_override.unwrap_or(u64::MAX))
            .min(u64::from(u32::MAX));
        limit & !3
    }

    /// This context (sharing its device) with buffer bindings capped at `bytes`, so tests can force many small
    /// chunks. The cap never raises the adapter's limits.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `bytes < 4`.
    pub fn with_max_chunk_bytes(mut self, bytes: u64) -> Result<Self> {
        if bytes < 4 {
            return Err(Error::invalid("max_chunk_bytes", format!("must be at least 4 bytes, found {bytes}")));
        }
        self.chunk_override = Some(bytes);
        Ok(self)
    }

    /// Runs `f` inside out-of-memory, validation and internal error scopes; a captured error becomes
    /// [`Error::Gpu`] for `operation` (which should carry the sizes involved). Fails at once on a lost device.
    pub(crate) fn scoped<T>(&self, operation: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        if let Some(reason) = self.lost.lock().unwrap_or_else(PoisonError::into_inner).as_ref() {
            return Err(gpu_error(operation, format!("the device was lost earlier: {reason}")));
        }
        let out_of_memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let result = f();
        let captured = [internal, validation, out_of_memory].map(|scope| pollster::block_on(scope.pop()));
        if let Some(error) = captured.into_iter().flatten().next() {
            let kind = match error {
                wgpu::Error::OutOfMemory { .. } => "out of GPU memory",
                wgpu::Error::Validation { .. } => "validation error",
                wgpu::Error::Internal { .. } => "internal error",
            };
            return Err(gpu_error(operation, format!("{kind}: {}", error_chain(&error).trim_end())));
        }
        result
    }

    /// The compiled pipeline of `source`, compiling it on first use (once per device).
    pub(crate) fn kernel(&self, source: &KernelSource) -> Result<Arc<Kernel>> {
        let mut kernels = self.kernels.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(kernel) = kernels.get(source.name) {
            return Ok(Arc::clone(kernel));
        }
        let l = &self.limits;
        if source.workgroup_size > l.max_compute_workgroup_size_x
            || source.workgroup_size > l.max_compute_invocations_per_workgroup
            || source.workgroup_storage_bytes > l.max_compute_workgroup_storage_size
        {
            return Err(gpu_error(
                &format!("create pipeline {:?}", source.name),
                format!(
                    "needs workgroup size {} and {} B of workgroup storage; the adapter allows size {} \
                     (max_compute_workgroup_size_x), {} invocations and {} B",
                    source.workgroup_size,
                    source.workgroup_storage_bytes,
                    l.max_compute_workgroup_size_x,
                    l.max_compute_invocations_per_workgroup,
                    l.max_compute_workgroup_storage_size
                ),
            ));
        }
        let kernel = self.scoped(&format!("create pipeline {:?}", source.name), || {
            let module = self.device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(source.name),
                source: wgpu::ShaderSource::Wgsl(source.wgsl.into()),
            });
            let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(source.name),
                layout: None,
                module: &module,
                entry_point: Some(source.entry_point),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                cache: None,
            });
            let layout = pipeline.get_bind_group_layout(0);
            Ok(Arc::new(Kernel { name: source.name, pipeline, layout }))
        })?;
        kernels.insert(source.name, Arc::clone(&kernel));
        Ok(kernel)
    }

    /// A buffer of `size` bytes (rounded up to a multiple of 4, at least 4), after checking `size` against
    /// `max_buffer_size` and, for storage or uniform usage, the matching binding-size limit.
    pub(crate) fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> Result<wgpu::Buffer> {
        let l = &self.limits;
        let mut checks = vec![(l.max_buffer_size, "max_buffer_size")];
        if usage.contains(wgpu::BufferUsages::STORAGE) {
            checks.push((l.max_storage_buffer_binding_size, "max_storage_buffer_binding_size"));
        }
        if usage.contains(wgpu::BufferUsages::UNIFORM) {
            checks.push((l.max_uniform_buffer_binding_size, "max_uniform_buffer_binding_size"));
        }
        if let Some((limit, name)) = checks.into_iter().find(|&(limit, _)| size > limit) {
            return Err(gpu_error(
                &format!("allocate buffer {label:?}"),
                format!("{size} bytes requested, but the adapter's {name} is {limit} bytes"),
            ));
        }
        let size = size.max(4).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        Ok(self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        }))
    }

    /// A bind group for bind group 0 of `kernel`, binding `buffers[i]` whole at `@binding(i)`.
    pub(crate) fn bind_group(&self, kernel: &Kernel, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .zip(0u32..)
            .map(|(buffer, binding)| wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(kernel.name),
            layout: &kernel.layout,
            entries: &entries,
        })
    }

    /// Workgroups to dispatch along x for `items` independent items (rows) with a grid-stride loop in the
    /// shader: `items`, capped at `max_compute_workgroups_per_dimension`, and at least 1.
    pub(crate) fn workgroups(&self, items: usize) -> u32 {
        let cap = self.limits.max_compute_workgroups_per_dimension.max(1);
        u32::try_from(items).unwrap_or(u32::MAX).clamp(1, cap)
    }

    /// Records one compute pass (`kernel` with `bind_group` at group 0, `workgroups` × 1 × 1), then whatever
    /// `after` adds to the encoder (typically copies into a readback buffer), and submits it.
    pub(crate) fn dispatch(
        &self,
        kernel: &Kernel,
        bind_group: &wgpu::BindGroup,
        workgroups: u32,
        after: impl FnOnce(&mut wgpu::CommandEncoder),
    ) {
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(kernel.name) });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(kernel.name), timestamp_writes: None });
            pass.set_pipeline(&kernel.pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.dispatch_workgroups(workgroups, 1, 1);
        }
        after(&mut encoder);
        self.queue.submit([encoder.finish()]);
    }

    /// Waits for the queue, maps the first `len` elements of `staging` (a `MAP_READ | COPY_DST` buffer), copies
    /// them out and unmaps.
    pub(crate) fn read_back<T: bytemuck::Pod>(&self, staging: &wgpu::Buffer, len: usize) -> Result<Vec<T>> {
        let bytes = (len * size_of::<T>()) as u64;
        if bytes == 0 {
            return Ok(Vec::new());
        }
        let slice = staging.slice(..bytes);
        let (sender, receiver) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            // The receiver outlives the poll below; a failed send only means it is gone already.
            let _ = sender.send(result);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_error("wait for the queue", e.to_string()))?;
        let operation = format!("map {bytes} bytes of buffer for readback");
        match receiver.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(gpu_error(&operation, e.to_string())),
            Err(_) => {
                return Err(gpu_error(&operation, "the mapping callback never ran".to_string()));
            }
        }
        let values = {
            let view = slice.get_mapped_range().map_err(|e| gpu_error(&operation, e.to_string()))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        staging.unmap();
        Ok(values)
    }

    pub(crate) fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }
}

pub(crate) fn gpu_error(operation: &str, message: String) -> Error {
    Error::Gpu { operation: operation.to_string(), message }
}

/// `error` and its chain of sources, joined by ": " (wgpu's top-level message is often just "Validation Error";
/// the detail is in the sources).
fn error_chain(error: &dyn std::error::Error) -> String {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(inner) = source {
        let text = inner.to_string();
        let text = text.trim();
        if !text.is_empty() && !message.contains(text) {
            message.push_str(": ");
            message.push_str(text);
        }
        source = inner.source();
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A device for the unit tests, or `None` (printed) without an adapter unless `DYNID_REQUIRE_GPU=1`.
    fn context(test: &str) -> Option<GpuContext> {
        match GpuContext::new() {
            Ok(ctx) => Some(ctx),
            Err(e) if std::env::var("DYNID_REQUIRE_GPU").as_deref() == Ok("1") => panic!("{test}: {e}"),
            Err(e) => {
                println!("SKIP {test}: {e}");
                None
            }
        }
    }

    #[test]
    fn oversized_buffers_are_refused_before_allocation_with_both_sizes() {
        let Some(ctx) = context("oversized_buffers_are_refused_before_allocation_with_both_sizes") else { return };
        let limit = ctx.limits().max_storage_buffer_binding_size;
        let err = ctx.buffer("big", limit + 4, wgpu::BufferUsages::STORAGE).unwrap_err();
        let message = err.to_string();
        println!("{message}");
        assert!(message.contains(&(limit + 4).to_string()) && message.contains(&limit.to_string()), "{message}");
        assert!(message.contains("max_storage_buffer_binding_size") || message.contains("max_buffer_size"));
    }

    #[test]
    fn shader_errors_become_gpu_errors() {
        let Some(ctx) = context("shader_errors_become_gpu_errors") else { return };
        let bad = KernelSource {
            name: "broken",
            wgsl: "@compute @workgroup_size(64) fn main() { let x: u32 = undefined_name; }",
            entry_point: "main",
            workgroup_size: 64,
            workgroup_storage_bytes: 0,
        };
        let err = ctx.kernel(&bad).err().expect("an invalid shader must not compile");
        println!("{err}");
        let Error::Gpu { operation, message } = &err else { panic!("{err:?}") };
        assert!(operation.contains("broken") && message.contains("validation"), "{err}");
    }

    #[test]
    fn kernels_beyond_the_workgroup_limits_are_refused() {
        let Some(ctx) = context("kernels_beyond_the_workgroup_limits_are_refused") else { return };
        let too_big = KernelSource {
            name: "too_big",
            wgsl: "@compute @workgroup_size(1) fn main() {}",
            entry_point: "main",
            workgroup_size: 1,
            workgroup_storage_bytes: ctx.limits().max_compute_workgroup_storage_size + 1,
        };
        let err = ctx.kernel(&too_big).err().expect("limits must be checked");
        assert!(err.to_string().contains(&ctx.limits().max_compute_workgroup_storage_size.to_string()), "{err}");
    }
}
