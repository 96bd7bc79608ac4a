//! Instance, physical device choice, logical device, queue and allocator.

use super::{Check, GpuError};
use ash::{ext, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_void, CStr};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable the Khronos validation layer (with synchronization validation) and count its errors.
    pub validation: bool,
    /// Use this device (its index in `marrow devices`) instead of the preferred one.
    pub device: Option<usize>,
    /// Refuse allocations beyond this many bytes in all (to rehearse running out of memory).
    pub memory_budget: Option<u64>,
    /// Report the device lost at this queue submission (1 = the first) instead of making it,
    /// to rehearse a GPU reset.
    pub lose_device_at: Option<u64>,
}

impl ContextOptions {
    /// Validation on when `MARROW_VALIDATION` is set to anything but `0`; a device memory
    /// budget in bytes from `MARROW_GPU_MEMORY_BUDGET`; a lost device at the submission
    /// numbered by `MARROW_LOSE_DEVICE_AT`.
    pub fn from_env(device: Option<usize>) -> Self {
        let number = |name| std::env::var(name).ok().and_then(|v| v.trim().parse().ok());
        Self {
            validation: std::env::var("MARROW_VALIDATION").is_ok_and(|v| v != "0"),
            device,
            memory_budget: number("MARROW_GPU_MEMORY_BUDGET"),
            lose_device_at: number("MARROW_LOSE_DEVICE_AT"),
        }
    }
}

/// A physical device as `marrow devices` lists it.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: &'static str,
    pub api_version: String,
    pub driver: String,
    /// Why it cannot be used, if it cannot.
    pub unsuitable: Option<String>,
    rank: u32,
    queue_family: u32,
}

fn kind_and_rank(t: vk::PhysicalDeviceType) -> (&'static str, u32) {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => ("discrete GPU", 4),
        vk::PhysicalDeviceType::INTEGRATED_GPU => ("integrated GPU", 3),
        vk::PhysicalDeviceType::VIRTUAL_GPU => ("virtual GPU", 2),
        vk::PhysicalDeviceType::CPU => ("CPU", 1),
        _ => ("other", 0),
    }
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

fn describe(instance: &ash::Instance, index: usize, device: vk::PhysicalDevice) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: `device` was enumerated from `instance`; the chained driver properties struct is
    // core in Vulkan 1.2 and a valid pNext of VkPhysicalDeviceProperties2 for the 1.3
    // instance (a device below 1.2 may leave it unfilled: it is zeroed and only printed).
    unsafe { instance.get_physical_device_properties2(device, &mut props2) };
    let props = props2.properties;
    let name = props
        .device_name_as_c_str()
        .map_or("?".into(), |n| n.to_string_lossy().into_owned());
    let driver_name = driver
        .driver_name_as_c_str()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let driver_info = driver
        .driver_info_as_c_str()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let (kind, rank) = kind_and_rank(props.device_type);
    // SAFETY: `device` was enumerated from `instance`.
    let families = unsafe { instance.get_physical_device_queue_family_properties(device) };
    let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let family = families.iter().position(|f| f.queue_flags.contains(wanted));
    let mut features13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut features = vk::PhysicalDeviceFeatures2::default().push_next(&mut features13);
    // SAFETY: `device` was enumerated from `instance`, and the chained 1.3 features struct is a
    // valid pNext of VkPhysicalDeviceFeatures2 for the 1.3 instance; its values are used only
    // when the device reports 1.3 or later (checked just below).
    unsafe { instance.get_physical_device_features2(device, &mut features) };
    let unsuitable = if props.api_version < vk::API_VERSION_1_3 {
        Some(format!(
            "it supports Vulkan {}, marrow needs 1.3",
            version(props.api_version)
        ))
    } else if family.is_none() {
        Some("it has no queue with graphics and compute".into())
    } else if features13.dynamic_rendering == 0 || features13.synchronization2 == 0 {
        Some("it lacks dynamic rendering or synchronization2".into())
    } else {
        None
    };
    DeviceInfo {
        index,
        name,
        kind,
        api_version: version(props.api_version),
        driver: format!("{driver_name} {driver_info}").trim().to_string(),
        unsuitable,
        rank,
        queue_family: family.unwrap_or(0) as u32,
    }
}

fn load_entry() -> Result<ash::Entry, GpuError> {
    // SAFETY: the system's Vulkan loader is trusted to be a conforming one; the returned entry
    // keeps it loaded.
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))
}

fn create_instance(
    entry: &ash::Entry,
    validation: bool,
    window_extensions: &[*const std::ffi::c_char],
) -> Result<ash::Instance, GpuError> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"marrow")
        .engine_name(c"marrow")
        .api_version(vk::API_VERSION_1_3);
    let mut layers = Vec::new();
    let mut extensions = window_extensions.to_vec();
    if validation {
        // SAFETY: a global command of a loaded entry, with no arguments.
        let available = unsafe { entry.enumerate_instance_layer_properties() }
            .check("listing instance layers")?;
        if !available
            .iter()
            .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER))
        {
            return Err(GpuError::NoValidationLayer);
        }
        layers.push(VALIDATION_LAYER.as_ptr());
        extensions.push(ext::debug_utils::NAME.as_ptr());
    }
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    if validation {
        info = info.push_next(&mut features);
    }
    // SAFETY: the layers and extensions named are NUL-terminated constants, present (the
    // layer checked above, the window extensions asked of the loader), and `features` is only
    // chained with the validation layer that reads it.
    let instance = unsafe { entry.create_instance(&info, None) };
    match instance {
        // The loader's answer when it finds no driver at all.
        Err(vk::Result::ERROR_INCOMPATIBLE_DRIVER) => Err(GpuError::NoDevice),
        other => other.check("creating the Vulkan instance"),
    }
}

/// Every physical device, in the loader's order, with why any cannot be used.
pub fn list_devices() -> Result<Vec<DeviceInfo>, GpuError> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, false, &[])?;
    // SAFETY: `instance` is alive until destroyed below.
    let devices =
        unsafe { instance.enumerate_physical_devices() }.check("listing physical devices");
    let infos = devices.map(|d| {
        d.iter()
            .enumerate()
            .map(|(i, &p)| describe(&instance, i, p))
            .collect()
    });
    // SAFETY: nothing was created from the instance but the physical device list.
    unsafe { instance.destroy_instance(None) };
    infos
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    errors: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes a valid callback-data pointer (or null, which `as_ref` turns
    // into None) for the duration of the call.
    let message = unsafe { data.as_ref().and_then(|d| d.message_as_c_str()) }
        .map_or("(no message)".into(), |m| m.to_string_lossy());
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        // SAFETY: `errors` is the user data given with the messenger: the context's counter,
        // whose `Arc` the context keeps until after the messenger is destroyed.
        unsafe { &*(errors as *const AtomicUsize) }.fetch_add(1, Ordering::Relaxed);
        eprintln!("marrow: validation error: {message}");
    } else {
        eprintln!("marrow: validation warning: {message}");
    }
    vk::FALSE
}

/// The device marrow renders with, shared by everything that holds Vulkan objects.
pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    pub limits: vk::PhysicalDeviceLimits,
    /// The optional core features enabled on the device.
    pub features: vk::PhysicalDeviceFeatures,
    /// Shared (see [`Context::shared_allocator`]), and dropped before the device in `Drop`.
    allocator: ManuallyDrop<Arc<Mutex<Allocator>>>,
    memory_budget: Option<u64>,
    allocated: std::sync::atomic::AtomicU64,
    lose_device_at: Option<u64>,
    submissions: std::sync::atomic::AtomicU64,
    debug: Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// The window surface, for contexts made with [`Context::with_window`].
    pub surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    /// The native window under `surface`, held so that it outlives the surface (dropped after
    /// `Drop::drop` destroyed the surface).
    window: Option<Arc<dyn NativeWindow>>,
    validation_errors: Arc<AtomicUsize>,
}

/// A native window a surface can be made on, shareable between threads.
pub trait NativeWindow:
    raw_window_handle::HasDisplayHandle + raw_window_handle::HasWindowHandle + Send + Sync
{
}

impl<W> NativeWindow for W where
    W: raw_window_handle::HasDisplayHandle + raw_window_handle::HasWindowHandle + Send + Sync
{
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Arc<Self>, GpuError> {
        let entry = load_entry()?;
        let instance = create_instance(&entry, options.validation, &[])?;
        // From here on, a failure must not leak the instance; `entry` keeps the loader
        // library loaded until the instance is gone.
        match Self::with_instance(entry.clone(), instance.clone(), None, options) {
            Ok(ctx) => Ok(Arc::new(ctx)),
            Err(e) => {
                // SAFETY: `with_instance` destroys what it made before failing.
                unsafe { instance.destroy_instance(None) };
                Err(e)
            }
        }
    }

    /// A context that presents to `window`: its surface is created first, and only devices
    /// that can present to it are chosen. The context keeps `window` until its surface is gone.
    pub fn with_window(
        options: &ContextOptions,
        native: Arc<dyn NativeWindow>,
    ) -> Result<Arc<Self>, GpuError> {
        let display = native
            .display_handle()
            .map_err(|e| GpuError::Unsupported(format!("the window has no display handle: {e}")))?
            .as_raw();
        let window = native
            .window_handle()
            .map_err(|e| GpuError::Unsupported(format!("the window has no handle: {e}")))?
            .as_raw();
        let entry = load_entry()?;
        let extensions = ash_window::enumerate_required_extensions(display)
            .check("finding the window system's Vulkan extensions")?;
        let instance = create_instance(&entry, options.validation, extensions)?;
        let loader = ash::khr::surface::Instance::new(&entry, &instance);
        // SAFETY: the window handles are alive, since the context keeps `native` until the
        // surface is destroyed, and the instance has the extensions the window system needs.
        let surface =
            unsafe { ash_window::create_surface(&entry, &instance, display, window, None) }
                .check("creating the window surface");
        let surface = match surface {
            Ok(s) => s,
            Err(e) => {
                // SAFETY: nothing was created from the instance.
                unsafe { instance.destroy_instance(None) };
                return Err(e);
            }
        };
        match Self::with_instance(
            entry.clone(),
            instance.clone(),
            Some((loader.clone(), surface)),
            options,
        ) {
            Ok(mut ctx) => {
                ctx.window = Some(native);
                Ok(Arc::new(ctx))
            }
            Err(e) => {
                // SAFETY: `with_instance` destroys what it made before failing, so only the
                // surface is left, which goes before its instance.
                unsafe {
                    loader.destroy_surface(surface, None);
                    instance.destroy_instance(None);
                }
                Err(e)
            }
        }
    }

    fn with_instance(
        entry: ash::Entry,
        instance: ash::Instance,
        surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
        options: &ContextOptions,
    ) -> Result<Self, GpuError> {
        let validation_errors = Arc::new(AtomicUsize::new(0));
        let debug = if options.validation {
            let loader = ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                        | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message))
                .user_data(Arc::as_ptr(&validation_errors) as *mut c_void);
            // SAFETY: the instance has VK_EXT_debug_utils (asked for with validation), and the
            // user data outlives the messenger (see `on_message`).
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .check("creating the debug messenger")?;
            Some((loader, messenger))
        } else {
            None
        };
        let destroy_debug =
            |debug: &Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>| {
                if let Some((loader, messenger)) = debug {
                    // SAFETY: the messenger was made from this instance and is destroyed once.
                    unsafe { loader.destroy_debug_utils_messenger(*messenger, None) };
                }
            };
        let chosen = (|| {
            // SAFETY: `instance` is alive.
            let physical = unsafe { instance.enumerate_physical_devices() }
                .check("listing physical devices")?;
            let mut infos: Vec<DeviceInfo> = physical
                .iter()
                .enumerate()
                .map(|(i, &p)| describe(&instance, i, p))
                .collect();
            if let Some((loader, surface)) = &surface {
                for info in infos.iter_mut().filter(|i| i.unsuitable.is_none()) {
                    // SAFETY: the device and the surface belong to `instance`, and the family
                    // index is one of the device's (`describe` found it).
                    let presents = unsafe {
                        loader.get_physical_device_surface_support(
                            physical[info.index],
                            info.queue_family,
                            *surface,
                        )
                    };
                    if presents != Ok(true) {
                        info.unsuitable =
                            Some("its graphics queue cannot present to the window".into());
                    }
                }
            }
            let info = match options.device {
                Some(index) => {
                    let info = infos.get(index).ok_or(GpuError::NoSuchDevice {
                        index,
                        count: infos.len(),
                    })?;
                    if let Some(why) = &info.unsuitable {
                        return Err(GpuError::Unsuitable {
                            index,
                            name: info.name.clone(),
                            why: why.clone(),
                        });
                    }
                    info.clone()
                }
                None => infos
                    .iter()
                    .filter(|i| i.unsuitable.is_none())
                    .max_by_key(|i| (i.rank, std::cmp::Reverse(i.index)))
                    .cloned()
                    .ok_or(GpuError::NoDevice)?,
            };
            Ok((physical[info.index], info))
        })();
        let (physical, info) = match chosen {
            Ok(c) => c,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(info.queue_family)
            .queue_priorities(&priorities)];
        // `discard` compiles to demote-to-helper for Vulkan 1.3, a feature 1.3 requires.
        let mut features13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            .shader_demote_to_helper_invocation(true);
        // SAFETY: `physical` was enumerated from `instance`.
        let supported = unsafe { instance.get_physical_device_features(physical) };
        // Optional features used where present: one indirect call for many draws, and vertex
        // shaders that store (the readback of what the vertex path computes).
        let features = vk::PhysicalDeviceFeatures::default()
            .multi_draw_indirect(supported.multi_draw_indirect == vk::TRUE)
            .draw_indirect_first_instance(supported.draw_indirect_first_instance == vk::TRUE)
            .vertex_pipeline_stores_and_atomics(
                supported.vertex_pipeline_stores_and_atomics == vk::TRUE,
            );
        let device_extensions = [ash::khr::swapchain::NAME.as_ptr()];
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&features)
            .push_next(&mut features13);
        if surface.is_some() {
            device_info = device_info.enabled_extension_names(&device_extensions);
        }
        // SAFETY: the queue family exists, every feature enabled was reported supported (the
        // 1.3 ones by `describe`, the optional ones just above), and the swapchain extension
        // is asked for only with a surface that the device can present to.
        let created = unsafe { instance.create_device(physical, &device_info, None) };
        let device = match created.check("creating the logical device") {
            Ok(d) => d,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: nothing was created from the device.
                unsafe { device.destroy_device(None) };
                destroy_debug(&debug);
                return Err(GpuError::Allocation {
                    name: "the allocator".into(),
                    source,
                });
            }
        };
        // SAFETY: the device was created with one queue of this family.
        let queue = unsafe { device.get_device_queue(info.queue_family, 0) };
        // SAFETY: `physical` was enumerated from `instance`.
        let limits = unsafe { instance.get_physical_device_properties(physical) }.limits;
        Ok(Self {
            entry,
            instance,
            physical,
            device,
            queue,
            queue_family: info.queue_family,
            info,
            limits,
            features,
            allocator: ManuallyDrop::new(Arc::new(Mutex::new(allocator))),
            memory_budget: options.memory_budget,
            allocated: std::sync::atomic::AtomicU64::new(0),
            lose_device_at: options.lose_device_at,
            submissions: std::sync::atomic::AtomicU64::new(0),
            debug,
            surface,
            window: None,
            validation_errors,
        })
    }

    /// Submits to the queue; every submission goes through here.
    pub(crate) fn submit(
        &self,
        submits: &[vk::SubmitInfo2],
        fence: vk::Fence,
    ) -> Result<(), vk::Result> {
        let n = self.submissions.fetch_add(1, Ordering::Relaxed) + 1;
        if self.lose_device_at.is_some_and(|at| n >= at) {
            return Err(vk::Result::ERROR_DEVICE_LOST);
        }
        // SAFETY: callers submit command buffers they ended, with a fence that is unsignalled and
        // not pending; marrow uses the queue from one thread, as queue access must be
        // externally synchronised.
        unsafe { self.device.queue_submit2(self.queue, submits, fence) }
    }

    /// Waits until the device has finished everything submitted to it; `what` names the step
    /// in the error. Owners of what frames read call it in their `Drop` (see "GPU lifetimes" in
    /// [`crate::gpu`]) and ignore the error: a lost device runs nothing more.
    pub fn wait_idle(&self, what: &str) -> Result<(), GpuError> {
        // SAFETY: vkDeviceWaitIdle needs host access to the device's queues externally
        // synchronized; like `submit`, it is only called from the thread that drives the GPU.
        unsafe { self.device.device_wait_idle() }.check(what)
    }

    /// Allocates memory for `desc`, within the memory budget if one is set.
    pub(crate) fn allocate(
        &self,
        desc: &gpu_allocator::vulkan::AllocationCreateDesc,
    ) -> Result<gpu_allocator::vulkan::Allocation, GpuError> {
        let size = desc.requirements.size;
        if let Some(budget) = self.memory_budget {
            let used = self.allocated.load(Ordering::Relaxed);
            if used.saturating_add(size) > budget {
                return Err(GpuError::OutOfMemory {
                    name: desc.name.into(),
                    size,
                    budget,
                });
            }
        }
        let allocation =
            self.allocator()
                .allocate(desc)
                .map_err(|source| GpuError::Allocation {
                    name: desc.name.into(),
                    source,
                })?;
        self.allocated
            .fetch_add(allocation.size(), Ordering::Relaxed);
        Ok(allocation)
    }

    pub(crate) fn free(&self, allocation: gpu_allocator::vulkan::Allocation) {
        self.allocated
            .fetch_sub(allocation.size(), Ordering::Relaxed);
        let _ = self.allocator().free(allocation);
    }

    /// Fails when validation reported errors or an allocation outlived its owner (a leak), so
    /// tests and scripts notice; call once every other GPU object is gone.
    pub fn check_teardown(&self) -> Result<(), GpuError> {
        self.check_validation()?;
        let live: Vec<String> = self
            .allocator()
            .generate_report()
            .allocations
            .into_iter()
            .map(|a| a.name)
            .collect();
        if !live.is_empty() {
            return Err(GpuError::Leak(live.join(", ")));
        }
        Ok(())
    }

    /// The device's allocator, for a library that allocates through gpu-allocator itself (the
    /// viewer's panel renderer), so that its memory comes from the same blocks and shows in
    /// [`Context::check_teardown`]'s leak report. Such allocations are outside the memory
    /// budget. Whoever holds the clone also holds the context, and drops the clone first: the
    /// allocator must go before the device does.
    pub fn shared_allocator(&self) -> Arc<Mutex<Allocator>> {
        Arc::clone(&self.allocator)
    }

    fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        // A poisoned lock only means another thread panicked mid-allocation; the allocator's
        // bookkeeping is still consistent for freeing.
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Validation errors reported so far (always 0 without validation).
    pub fn validation_errors(&self) -> usize {
        self.validation_errors.load(Ordering::Relaxed)
    }

    /// Fails when validation reported errors, so tests and scripts notice them.
    pub fn check_validation(&self) -> Result<(), GpuError> {
        match self.validation_errors() {
            0 => Ok(()),
            n => Err(GpuError::Validation(n)),
        }
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: this is the last `Arc`, so every object made from the device is gone; after
        // the wait nothing runs, and children go before their parents: the allocator's memory
        // and the device, then the surface and the messenger, then the instance.
        unsafe {
            let _ = self.device.device_wait_idle();
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some((loader, surface)) = self.surface.take() {
                loader.destroy_surface(surface, None);
            }
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
