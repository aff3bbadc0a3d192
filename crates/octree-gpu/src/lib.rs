//! Octant's shell drawn as surfels with hardware support (the paper's GPU
//! path), through `wgpu` on Vulkan: every boundary leaf uploaded once as a
//! [`Surfel`] (cell position and size, normal, colour, leaf index, the
//! surface channel's plane), drawn in one instanced draw per frame with a
//! depth test into offscreen targets, and read back into the same
//! [`RenderedFrame`] the CPU renderers give (RGB, hit distance, leaf ids), so
//! `octree render --gpu` writes the same outputs and `--verify` compares
//! them with full tracing.
//!
//! Headless only: no window, no surface. Machines without a GPU run it on
//! Mesa's software Vulkan (lavapipe, Debian's `mesa-vulkan-drivers`); no
//! adapter at all is [`GpuError::NoAdapter`].
//!
//! Exactness: this is a rasteriser, not the exact traversal. With
//! [`SurfelShape::Cube`] the nearest cube face at a pixel centre is the
//! ray caster's first leaf except where `f32` depth ties at shared edges
//! and silhouettes; the colour of a leaf is the CPU's byte for byte when
//! the tree stores normals (computed on the CPU at upload). Squares and
//! discs approximate the surface and differ more (the accuracy table in
//! docs/BENCHMARKS.md).
//!
//! Must never: be needed by the crates below it (the default build of the
//! `octree` command has no GPU stack; its `gpu` feature pulls this crate),
//! or write to disk (the caller writes the outputs).

use std::time::Instant;

use octree_core::Tree;
use octree_render::{Camera, FrameContext, FrameStats, MISS, Provenance, RenderedFrame, Shading};

mod surfels;

pub use surfels::{FINAL_COLOUR, Surfel, SurfelError, SurfelShape, Surfels, pack_normal};

/// What can go wrong on the GPU path.
#[derive(Debug)]
pub enum GpuError {
    /// No Vulkan adapter (install a driver, or Mesa's lavapipe:
    /// `apt-get install mesa-vulkan-drivers`).
    NoAdapter(String),
    /// The adapter refused a device.
    Device(String),
    /// The tree cannot be drawn as asked.
    Surfels(SurfelError),
    /// A draw or a read-back failed.
    Frame(String),
}

impl std::fmt::Display for GpuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GpuError::NoAdapter(why) => write!(
                f,
                "no GPU adapter: {why} (a machine without a GPU can use Mesa's software Vulkan: apt-get install mesa-vulkan-drivers)"
            ),
            GpuError::Device(why) => write!(f, "the GPU refused a device: {why}"),
            GpuError::Surfels(e) => write!(f, "{e}"),
            GpuError::Frame(why) => write!(f, "GPU frame failed: {why}"),
        }
    }
}

impl std::error::Error for GpuError {}

impl From<SurfelError> for GpuError {
    fn from(e: SurfelError) -> GpuError {
        GpuError::Surfels(e)
    }
}

/// A GPU device and queue.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
}

/// Lights the shader takes: every light a scene may have (the WGSL
/// `View.lights` array has this length).
const SHADER_LIGHTS: usize = octree_render::MAX_LIGHTS;
const _: () = assert!(SHADER_LIGHTS == 4, "surfel.wgsl's View.lights holds 4 lights");

/// The uniform block (`View` in `surfel.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewBlock {
    right: [f32; 4],
    up: [f32; 4],
    forward: [f32; 4],
    eye: [f32; 4],
    lights: [[f32; 4]; SHADER_LIGHTS],
    params: [f32; 4],
}

/// Surfels on the GPU, ready to draw from any camera.
pub struct SurfelScene {
    shape: SurfelShape,
    origin: [f64; 3],
    count: u64,
    bytes: u64,
    /// One storage buffer per chunk (each within the adapter's binding
    /// limit), with its bind group and surfel count.
    chunks: Vec<(wgpu::BindGroup, u32)>,
    uniform: wgpu::Buffer,
    pipeline: wgpu::RenderPipeline,
    upload_seconds: f64,
    /// The near plane, world units.
    near: f64,
}

impl SurfelScene {
    /// Surfels uploaded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Bytes of surfel records on the GPU.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Seconds the upload took (records made on the CPU, buffers written).
    pub fn upload_seconds(&self) -> f64 {
        self.upload_seconds
    }

    /// The shape drawn.
    pub fn shape(&self) -> SurfelShape {
        self.shape
    }
}

/// Formats of the three targets: colour, leaf id, hit distance.
const COLOUR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const IDS: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DIST: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Gpu {
    /// The first Vulkan adapter (a real GPU before a software one).
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] when there is none, [`GpuError::Device`] when
    /// it refuses a device.
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(&wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..Default::default()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("octant"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(Gpu { device, queue, info })
    }

    /// The adapter's name and driver, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), Mesa 22.3.6".
    pub fn adapter(&self) -> String {
        format!(
            "{} ({:?}), {}",
            self.info.name, self.info.device_type, self.info.driver_info
        )
    }

    /// Make `tree`'s surfels (coloured by `shading`) and upload them.
    /// With the tree's surface channel and `surface`, cubes move their hit
    /// onto the leaf's plane and squares and discs lie on it.
    ///
    /// # Errors
    /// [`GpuError::Surfels`] when the tree cannot be drawn with `shape`.
    pub fn upload(
        &self,
        tree: &Tree,
        shading: &Shading,
        shape: SurfelShape,
        surface: bool,
    ) -> Result<SurfelScene, GpuError> {
        let start = Instant::now();
        let mut s = Surfels::new(tree, shading, shape)?;
        if !surface {
            for r in &mut s.surfels {
                r.flags &= 0xff;
            }
        }
        let planes = surface && tree.channels().surface.is_some();
        let limits = self.device.limits();
        let max_binding = (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        let per_chunk = (max_binding / std::mem::size_of::<Surfel>() as u64).max(1) as usize;
        let uniform = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view"),
            size: std::mem::size_of::<ViewBlock>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = self.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("surfels"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let mut chunks = Vec::new();
        for part in s.surfels.chunks(per_chunk) {
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("surfels"),
                size: std::mem::size_of_val(part) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.queue.write_buffer(&buffer, 0, bytemuck::cast_slice(part));
            let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("surfels"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: buffer.as_entire_binding(),
                    },
                ],
            });
            chunks.push((group, part.len() as u32));
        }
        let module = self.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("surfel.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("surfel.wgsl").into()),
        });
        let pipeline_layout = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("surfels"),
            bind_group_layouts: &[&layout],
            push_constant_ranges: &[],
        });
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let fragment = if planes && shape == SurfelShape::Cube {
            "fs_surface"
        } else {
            "fs"
        };
        let pipeline = self.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("surfels"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: true,
                depth_compare: wgpu::CompareFunction::Greater,
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(fragment),
                compilation_options: Default::default(),
                targets: &[target(COLOUR), target(IDS), target(DIST)],
            }),
            multiview: None,
            cache: None,
        });
        // The near plane: a thousandth of a depth-14 cell (one integer unit),
        // so that nothing in front of the eye by more than that is clipped.
        let near = 1e-3 / tree.frame().scale();
        let count = s.surfels.len() as u64;
        let bytes = s.bytes();
        let mut scene = SurfelScene {
            shape,
            origin: s.origin,
            count,
            bytes,
            chunks,
            uniform,
            pipeline,
            upload_seconds: 0.0,
            near,
        };
        // One tiny frame, so that the driver compiles the pipeline now (Mesa
        // compiles on first draw) and frame times are a frame's.
        let probe = Camera::new([0.0, 0.0, 1.0], [0.0; 3], [0.0, 1.0, 0.0], 45.0, 8, 8)
            .map_err(|e| GpuError::Frame(e.to_string()))?;
        self.draw(&scene, &probe, &Shading::default())?;
        scene.upload_seconds = start.elapsed().as_secs_f64();
        Ok(scene)
    }

    /// Draw `scene` from `camera` and read the frame back. `shading` gives
    /// the background and, for trees without normals, the lights.
    ///
    /// # Errors
    /// [`GpuError::Frame`] when the read-back fails.
    pub fn render(
        &self,
        tree: &Tree,
        scene: &SurfelScene,
        camera: &Camera,
        shading: &Shading,
        want_depth: bool,
        want_ids: bool,
    ) -> Result<RenderedFrame, GpuError> {
        let (w, h) = (camera.width(), camera.height());
        let start = Instant::now();
        let planes = self.draw(scene, camera, shading)?;
        let seconds = start.elapsed().as_secs_f64();
        let n = w as usize * h as usize;
        let rgb: Vec<u8> = planes[0].chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let ids: Vec<u32> = bytemuck::pod_collect_to_vec(&planes[1]);
        let dist: Vec<f32> = bytemuck::pod_collect_to_vec(&planes[2]);
        let depth = want_depth.then(|| {
            ids.iter()
                .zip(&dist)
                .map(|(&i, &t)| if i == MISS { f32::INFINITY } else { t })
                .collect()
        });
        let hits = ids.iter().filter(|&&i| i != MISS).count() as u64;
        let how = ids
            .iter()
            .map(|&i| {
                if i == MISS {
                    Provenance::NotWritten
                } else {
                    Provenance::Drawn
                }
            })
            .collect();
        let ctx = FrameContext::new(tree, camera, shading);
        let effective = octree_render::count_effective(&ctx);
        let mut stats = FrameStats {
            schedule: format!("gpu-{}", scene.shape.name()),
            width: w,
            height: h,
            threads: 1,
            pixels: n as u64,
            hits,
            leaves_drawn: scene.count,
            seconds,
            effective_rays: effective,
            ..FrameStats::default()
        };
        stats.finish();
        Ok(RenderedFrame {
            width: w,
            height: h,
            rgb,
            depth,
            ids: want_ids.then_some(ids),
            how,
            stats,
        })
    }

    /// Draw `scene` and read back the three targets (tight rows of 4-byte
    /// texels: RGBA8, leaf id, hit distance).
    fn draw(&self, scene: &SurfelScene, camera: &Camera, shading: &Shading) -> Result<Vec<Vec<u8>>, GpuError> {
        let (w, h) = (camera.width(), camera.height());
        let f32s = |v: [f64; 3], w: f64| [v[0] as f32, v[1] as f32, v[2] as f32, w as f32];
        let tan_half = camera.tan_half();
        let aspect = w as f64 / h as f64;
        let eye = camera.eye();
        let mut lights = [[0.0f32; 4]; SHADER_LIGHTS];
        let ls = shading.lights.lights();
        for (slot, l) in lights.iter_mut().zip(ls) {
            let d = l.dir();
            *slot = [d[0], d[1], d[2], l.intensity()];
        }
        let block = ViewBlock {
            right: f32s(camera.right(), 1.0 / (tan_half * aspect)),
            up: f32s(camera.up_ortho(), 1.0 / tan_half),
            forward: f32s(camera.forward(), scene.near),
            eye: f32s([0, 1, 2].map(|a| eye[a] - scene.origin[a]), scene.shape.code() as f64),
            lights,
            params: [shading.lights.ambient(), ls.len().min(SHADER_LIGHTS) as f32, 0.0, 0.0],
        };
        self.queue.write_buffer(&scene.uniform, 0, bytemuck::bytes_of(&block));
        let extent = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        let texture = |format, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let out_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let targets = [
            texture(COLOUR, out_usage),
            texture(IDS, out_usage),
            texture(DIST, out_usage),
        ];
        let depth = texture(DEPTH, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let views: Vec<wgpu::TextureView> = targets.iter().map(|t| t.create_view(&Default::default())).collect();
        let depth_view = depth.create_view(&Default::default());
        let bg = shading.background.map(|c| c as f64 / 255.0);
        let clears = [
            wgpu::Color {
                r: bg[0],
                g: bg[1],
                b: bg[2],
                a: 1.0,
            },
            wgpu::Color {
                r: MISS as f64,
                g: 0.0,
                b: 0.0,
                a: 0.0,
            },
            wgpu::Color {
                r: f64::INFINITY,
                g: 0.0,
                b: 0.0,
                a: 0.0,
            },
        ];
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
            .iter()
            .zip(clears)
            .map(|(view, clear)| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let mut encoder = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("surfels"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
            });
            pass.set_pipeline(&scene.pipeline);
            for (group, n) in &scene.chunks {
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..scene.shape.vertices(), 0..*n);
            }
        }
        // Read back: rows padded to the copy alignment.
        let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readbacks: Vec<wgpu::Buffer> = targets
            .iter()
            .map(|t| {
                let b = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("read-back"),
                    size: row as u64 * h as u64,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                encoder.copy_texture_to_buffer(
                    t.as_image_copy(),
                    wgpu::TexelCopyBufferInfo {
                        buffer: &b,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(row),
                            rows_per_image: Some(h),
                        },
                    },
                    extent,
                );
                b
            })
            .collect();
        self.queue.submit([encoder.finish()]);
        let mut planes: Vec<Vec<u8>> = Vec::with_capacity(3);
        for b in &readbacks {
            let slice = b.slice(..);
            let (tx, rx) = std::sync::mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Frame(e.to_string()))?;
            rx.recv()
                .map_err(|e| GpuError::Frame(e.to_string()))?
                .map_err(|e| GpuError::Frame(e.to_string()))?;
            let data = slice.get_mapped_range();
            let mut tight = Vec::with_capacity(w as usize * h as usize * 4);
            for y in 0..h as usize {
                let r = y * row as usize;
                tight.extend_from_slice(&data[r..r + w as usize * 4]);
            }
            drop(data);
            b.unmap();
            planes.push(tight);
        }
        Ok(planes)
    }
}
