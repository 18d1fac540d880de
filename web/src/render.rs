//! The wgpu renderer: one line pipeline and one instanced mesh pipeline (opaque and
//! blended), drawing what the app builds each frame on the CPU.

use wgpu::util::DeviceExt as _;

use crate::geometry::{
    INSTANCE_FLOATS, Instances, LINE_FLOATS, Lines, MESH_FLOATS, MeshRange, Meshes,
};
use crate::math::Mat4;

const SHADER: &str = r#"
struct Globals { view_proj: mat4x4<f32>, light_dir: vec4<f32> };
@group(0) @binding(0) var<uniform> g: Globals;

struct LineOut { @builtin(position) pos: vec4<f32>, @location(0) colour: vec4<f32> };

@vertex
fn vs_line(@location(0) p: vec3<f32>, @location(1) c: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.pos = g.view_proj * vec4<f32>(p, 1.0);
    out.colour = c;
    return out;
}

@fragment
fn fs_line(i: LineOut) -> @location(0) vec4<f32> { return i.colour; }

struct MeshOut { @builtin(position) pos: vec4<f32>, @location(0) colour: vec4<f32> };

@vertex
fn vs_mesh(
    @location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) shade: f32,
    @location(3) m0: vec4<f32>, @location(4) m1: vec4<f32>, @location(5) m2: vec4<f32>,
    @location(6) m3: vec4<f32>, @location(7) colour: vec4<f32>,
) -> MeshOut {
    let model = mat4x4<f32>(m0, m1, m2, m3);
    var out: MeshOut;
    out.pos = g.view_proj * (model * vec4<f32>(p, 1.0));
    let nw = normalize((model * vec4<f32>(n, 0.0)).xyz);
    let light = 0.35 + 0.65 * max(dot(nw, normalize(g.light_dir.xyz)), 0.0);
    out.colour = vec4<f32>(min(colour.rgb * shade * light, vec3<f32>(1.0)), colour.a);
    return out;
}

@fragment
fn fs_mesh(i: MeshOut) -> @location(0) vec4<f32> { return i.colour; }
"#;

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// A vertex buffer that grows when the data outgrows it.
struct DynBuffer {
    buffer: wgpu::Buffer,
    capacity_bytes: u64,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl DynBuffer {
    fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages) -> Self {
        let capacity_bytes = 64 * 1024;
        Self {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity_bytes,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity_bytes,
            usage,
            label,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[f32]) {
        let bytes = (data.len() * 4) as u64;
        if bytes > self.capacity_bytes {
            self.capacity_bytes = bytes.next_power_of_two();
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: self.capacity_bytes,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if bytes > 0 {
            queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(data));
        }
    }
}

/// One instanced draw: a mesh and how many instances of the shared instance buffer.
pub struct Batch<'a> {
    /// Which mesh.
    pub mesh: MeshRange,
    /// The instances.
    pub instances: &'a Instances,
    /// Blended, without depth writes (glows, flashes).
    pub blended: bool,
}

/// The renderer.
pub struct Renderer {
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    depth: wgpu::TextureView,
    line_pipeline: wgpu::RenderPipeline,
    mesh_pipeline: wgpu::RenderPipeline,
    blend_pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    mesh_vertices: wgpu::Buffer,
    line_buffer: DynBuffer,
    instance_buffer: DynBuffer,
    instance_scratch: Vec<f32>,
    /// The meshes' ranges in the mesh buffer.
    pub meshes: Meshes,
    /// The backend in use, for the status line ("WebGPU" or "WebGL2").
    pub backend: &'static str,
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

impl Renderer {
    /// Opens the GPU on `canvas`: WebGPU when available (unless `force_gl`), else WebGL2.
    pub async fn new(canvas: web_sys::HtmlCanvasElement, force_gl: bool) -> Result<Self, String> {
        let width = canvas.width().max(1);
        let height = canvas.height().max(1);
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = if force_gl {
            wgpu::Backends::GL
        } else {
            wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL
        };
        let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("no drawing surface: {e}"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                ..Default::default()
            })
            .await
            .map_err(|e| format!("no GPU adapter: {e}"))?;
        let backend = match adapter.get_info().backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU",
            _ => "WebGL2",
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("swarmdeck"),
                required_features: wgpu::Features::empty(),
                required_limits: wgpu::Limits::downlevel_webgl2_defaults()
                    .using_resolution(adapter.limits()),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::default(),
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| format!("no GPU device: {e}"))?;
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or("the surface offers no format")?;
        let mut config = surface
            .get_default_config(&adapter, width, height)
            .ok_or("the surface is not supported by the adapter")?;
        config.format = format;
        config.present_mode = wgpu::PresentMode::Fifo;
        surface.configure(&device, &config);

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("swarmdeck shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: 80,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("swarmdeck"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let blend = Some(wgpu::BlendState::ALPHA_BLENDING);
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: (LINE_FLOATS * 4) as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attrs,
        };
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32];
        let inst_attrs = wgpu::vertex_attr_array![
            3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4
        ];
        let mesh_layouts = [
            Some(wgpu::VertexBufferLayout {
                array_stride: (MESH_FLOATS * 4) as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attrs,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: (INSTANCE_FLOATS * 4) as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &inst_attrs,
            }),
        ];
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        topology: wgpu::PrimitiveTopology,
                        blended: bool,
                        depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: if blended { blend } else { None },
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let line_pipeline = pipeline(
            "lines",
            "vs_line",
            "fs_line",
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
            true,
            true,
        );
        let mesh_pipeline = pipeline(
            "meshes",
            "vs_mesh",
            "fs_mesh",
            &mesh_layouts,
            wgpu::PrimitiveTopology::TriangleList,
            false,
            true,
        );
        let blend_pipeline = pipeline(
            "glows",
            "vs_mesh",
            "fs_mesh",
            &mesh_layouts,
            wgpu::PrimitiveTopology::TriangleList,
            true,
            false,
        );
        let meshes = Meshes::build();
        let mesh_vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("meshes"),
            contents: bytemuck::cast_slice(&meshes.floats),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let depth = depth_view(&device, width, height);
        Ok(Self {
            line_buffer: DynBuffer::new(&device, "lines", wgpu::BufferUsages::VERTEX),
            instance_buffer: DynBuffer::new(&device, "instances", wgpu::BufferUsages::VERTEX),
            instance_scratch: Vec::new(),
            surface,
            device,
            queue,
            config,
            depth,
            line_pipeline,
            mesh_pipeline,
            blend_pipeline,
            globals,
            bind_group,
            mesh_vertices,
            meshes,
            backend,
        })
    }

    /// Follows the canvas size [device px].
    pub fn resize(&mut self, width: u32, height: u32) {
        let (w, h) = (width.max(1), height.max(1));
        if (w, h) != (self.config.width, self.config.height) {
            self.config.width = w;
            self.config.height = h;
            self.surface.configure(&self.device, &self.config);
            self.depth = depth_view(&self.device, w, h);
        }
    }

    /// Draws one frame: opaque batches, then lines, then blended batches.
    pub fn draw(&mut self, view_proj: &Mat4, lines: &Lines, batches: &[Batch<'_>]) {
        let texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return;
            }
            _ => return,
        };
        let mut globals = [0.0f32; 20];
        globals[..16].copy_from_slice(view_proj);
        globals[16..19].copy_from_slice(&[0.35, -0.5, 0.8]);
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::cast_slice(&globals));
        self.line_buffer
            .write(&self.device, &self.queue, &lines.floats);
        self.instance_scratch.clear();
        let mut offsets = Vec::with_capacity(batches.len());
        for b in batches {
            offsets.push((self.instance_scratch.len() * 4) as u64);
            self.instance_scratch.extend_from_slice(&b.instances.floats);
        }
        self.instance_buffer
            .write(&self.device, &self.queue, &self.instance_scratch);

        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.075,
                            g: 0.085,
                            b: 0.11,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            let draw_batches = |pass: &mut wgpu::RenderPass<'_>, blended: bool| {
                for (b, offset) in batches.iter().zip(&offsets) {
                    if b.blended != blended || b.instances.is_empty() {
                        continue;
                    }
                    pass.set_pipeline(if blended {
                        &self.blend_pipeline
                    } else {
                        &self.mesh_pipeline
                    });
                    pass.set_vertex_buffer(0, self.mesh_vertices.slice(..));
                    pass.set_vertex_buffer(1, self.instance_buffer.buffer.slice(*offset..));
                    pass.draw(
                        b.mesh.first..b.mesh.first + b.mesh.count,
                        0..b.instances.len(),
                    );
                }
            };
            draw_batches(&mut pass, false);
            if lines.vertices() > 0 {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_vertex_buffer(0, self.line_buffer.buffer.slice(..));
                pass.draw(0..lines.vertices(), 0..1);
            }
            draw_batches(&mut pass, true);
        }
        self.queue.submit([encoder.finish()]);
        self.queue.present(texture);
    }
}
