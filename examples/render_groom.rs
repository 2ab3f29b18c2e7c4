//! A renderer's use of splajn: tessellates `examples/groom.hair` with
//! `GpuContext::evaluate_to_buffers` into this program's own vertex
//! buffers on its own wgpu device, draws the strands as lines into an
//! offscreen texture, and saves it as a PNG. The samples never leave the GPU.
//!
//! With `--tubes` it draws the strands as tube meshes instead: the samples
//! with their derivatives, each strand's rotation-minimising frames
//! (`splajn::frames`) and a tube of 8 sides swept along them with the
//! file's thickness as diameter (`splajn::mesh`), lit by their normals.
//!
//! It then checks the picture: enough of it must be hair, spread over the
//! frame, or it exits non-zero (`scripts/test.sh` runs it on lavapipe).
//!
//! Run: `cargo run --release --example render_groom [-- [--tubes] OUT.png [WIDTH HEIGHT]]`

use std::process::ExitCode;
use std::time::Instant;

use glam::{Mat4, Vec3, Vec4};
use splajn::frames::rotation_minimizing_f32;
use splajn::gpu::{GpuContext, GpuOptions};
use splajn::mesh::Mesh;
use splajn::io::hair::HairFile;
use splajn::table::SegmentTable;
use splajn::{CardinalEnds, Curve, Points, Sampling};
use wgpu::util::DeviceExt;

/// Samples per segment, as in the README's quick start.
const PER_SEGMENT: u32 = 8;
const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Linear RGB of the background, a dark slate.
const BACKGROUND: [f64; 3] = [0.018, 0.022, 0.032];
/// The check: at least this fraction of the pixels is hair...
const MIN_COVERAGE: f64 = 0.05;
/// ...and the hair spans at least this fraction of the width and the height.
const MIN_EXTENT: f64 = 0.5;

// The camera and what the vertex shaders hand the fragment shader.
const COMMON: &str = r"
struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light: vec4<f32>,
    forward: vec4<f32>,
    // Distance along `forward` of the groom's near end, and its depth.
    depth: vec4<f32>,
}
@group(0) @binding(0) var<uniform> camera: Camera;

struct Out {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
}

@fragment
fn fs(in: Out) -> @location(0) vec4<f32> {
    return vec4(in.color, 1.0);
}
";

const SHADER: &str = r"
// Kajiya-Kay shading from the spline's tangent (the evaluator's velocity)
// of the file's sRGB colour, darker towards the root and with depth.
@vertex
fn vs(@location(0) position: vec4<f32>, @location(1) velocity: vec4<f32>, @location(2) shading: vec4<f32>) -> Out {
    let along = shading.w;
    let t = velocity.xyz / max(length(velocity.xyz), 1e-12);
    let l = camera.light.xyz;
    let v = normalize(camera.eye.xyz - position.xyz);
    let h = normalize(l + v);
    let tl = dot(t, l);
    let th = dot(t, h);
    let diffuse = sqrt(max(1.0 - tl * tl, 0.0));
    let specular = pow(sqrt(max(1.0 - th * th, 0.0)), 80.0);
    let base = pow(shading.rgb, vec3(2.2)) * mix(0.15, 1.6, smoothstep(0.0, 1.0, along));
    let depth = clamp((dot(position.xyz - camera.eye.xyz, camera.forward.xyz) - camera.depth.x) / camera.depth.y, 0.0, 1.0);
    let lit = base * (0.2 + 0.8 * diffuse) + vec3(0.9, 0.75, 0.55) * (0.8 * specular * along);
    var out: Out;
    out.clip = camera.view_proj * vec4(position.xyz, 1.0);
    out.color = lit * mix(1.0, 0.3, depth);
    return out;
}

";

// Tubes: Blinn–Phong from the mesh's normals, with the same colours.
const TUBE_SHADER: &str = r"
@vertex
fn vs(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) shading: vec4<f32>) -> Out {
    let along = shading.w;
    let n = normalize(normal);
    let l = camera.light.xyz;
    let v = normalize(camera.eye.xyz - position);
    let h = normalize(l + v);
    let diffuse = max(dot(n, l), 0.0);
    let specular = pow(max(dot(n, h), 0.0), 40.0);
    let base = pow(shading.rgb, vec3(2.2)) * mix(0.15, 1.6, smoothstep(0.0, 1.0, along));
    let depth = clamp((dot(position - camera.eye.xyz, camera.forward.xyz) - camera.depth.x) / camera.depth.y, 0.0, 1.0);
    let lit = base * (0.25 + 0.9 * diffuse) + vec3(0.9, 0.75, 0.55) * (0.5 * specular * along);
    var out: Out;
    out.clip = camera.view_proj * vec4(position, 1.0);
    out.color = lit * mix(1.0, 0.3, depth);
    return out;
}

";

/// Sides of the tubes of `--tubes`.
const TUBE_SIDES: u32 = 8;

struct Args {
    out: std::path::PathBuf,
    width: u32,
    height: u32,
    tubes: bool,
}

fn main() -> ExitCode {
    match parse_args().and_then(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("render_groom: {e}");
            ExitCode::FAILURE
        }
    }
}

fn parse_args() -> Result<Args, String> {
    let usage = "usage: render_groom [--tubes] [OUT.png [WIDTH HEIGHT]]";
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let tubes = args.first().is_some_and(|a| a == "--tubes");
    if tubes {
        args.remove(0);
    }
    let size = |s: &str| s.parse::<u32>().ok().filter(|n| (16..=8192).contains(n)).ok_or(format!("{s:?} is not a size from 16 to 8192 pixels; {usage}"));
    let default_out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/groom.png");
    match args.as_slice() {
        [] => Ok(Args { out: default_out, width: 800, height: 600, tubes }),
        [h] if h == "-h" || h == "--help" => Err(usage.into()),
        [out] => Ok(Args { out: out.into(), width: 800, height: 600, tubes }),
        [out, w, h] => Ok(Args { out: out.into(), width: size(w)?, height: size(h)?, tubes }),
        _ => Err(usage.into()),
    }
}

fn run(args: Args) -> Result<(), String> {
    let start = Instant::now();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/groom.hair");
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let hair = HairFile::parse(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;

    let curves = hair.strands().map(|s| Curve::catmull_rom(&Points::new(s)?, CardinalEnds::Duplicate)).collect::<Result<Vec<_>, _>>().map_err(|e| e.to_string())?;
    let table = SegmentTable::new(&curves, Sampling::uniform(PER_SEGMENT).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
    let built = start.elapsed();

    // The renderer owns the device; splajn gets a handle to the same one.
    // WGPU_BACKEND (vulkan, gl, ...) picks the backends to look at.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions { power_preference: wgpu::PowerPreference::HighPerformance, ..Default::default() }))
        .map_err(|e| format!("no GPU adapter ({e}); on Linux, install Mesa's lavapipe: apt-get install mesa-vulkan-drivers"))?;
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("render_groom"),
        required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        ..Default::default()
    }))
    .map_err(|e| format!("could not create a device on {}: {e}", info.name))?;
    let max = device.limits().max_texture_dimension_2d;
    if args.width > max || args.height > max {
        return Err(format!("{}×{} is larger than the device's textures ({max})", args.width, args.height));
    }
    let mut splajn = GpuContext::from_device(device.clone(), queue.clone(), GpuOptions::default()).map_err(|e| e.to_string())?;

    let eval_start = Instant::now();
    let (draw, evaluated, what) = if args.tubes {
        // The samples come back to the CPU for their frames and meshes.
        let (mut p, mut v) = (vec![Vec4::ZERO; table.samples], vec![Vec4::ZERO; table.samples]);
        splajn.evaluate(&table, &mut p, Some(&mut v)).map_err(|e| e.to_string())?;
        let evaluated = eval_start.elapsed();
        (tubes(&device, &hair, &table, &p, &v), evaluated, format!("tubes of {TUBE_SIDES} sides"))
    } else {
        // Storage for the evaluator, vertex buffers for the draw.
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX;
        let size = (table.samples * std::mem::size_of::<Vec4>()) as u64;
        let positions = device.create_buffer(&wgpu::BufferDescriptor { label: Some("groom positions"), size, usage, mapped_at_creation: false });
        let velocities = device.create_buffer(&wgpu::BufferDescriptor { label: Some("groom velocities"), size, usage, mapped_at_creation: false });
        splajn.evaluate_to_buffers(&table, &positions, Some(&velocities)).map_err(|e| e.to_string())?;
        let evaluated = eval_start.elapsed();
        (lines(&device, &hair, &table, positions, velocities), evaluated, "lines".to_string())
    };

    let render_start = Instant::now();
    let pixels = render(&device, &queue, &adapter, &hair, &draw, &args)?;
    let rendered = render_start.elapsed();
    write_png(&args, &pixels)?;

    let kernel = splajn.last_kernel_seconds().map_or(String::new(), |s| format!(", kernel {:.2} ms", s * 1e3));
    println!("{} on {:?}: {} strands, {} samples ({PER_SEGMENT} per segment, Catmull–Rom) as {what}", info.name, info.backend, curves.len(), table.samples);
    println!(
        "curves and table {:.1} ms, evaluation {:.1} ms{kernel}, geometry, draw and readback {:.1} ms, total {:.1} ms",
        built.as_secs_f64() * 1e3,
        evaluated.as_secs_f64() * 1e3,
        rendered.as_secs_f64() * 1e3,
        start.elapsed().as_secs_f64() * 1e3
    );
    let (coverage, extent) = measure(&pixels, args.width, args.height);
    println!("wrote {} ({}×{}): {:.1} % hair, spanning {:.0} % × {:.0} % of the frame", args.out.display(), args.width, args.height, coverage * 100.0, extent[0] * 100.0, extent[1] * 100.0);
    if coverage < MIN_COVERAGE || extent[0] < MIN_EXTENT || extent[1] < MIN_EXTENT {
        return Err(format!("the picture is wrong: want at least {:.0} % hair spanning {:.0} % of each side", MIN_COVERAGE * 100.0, MIN_EXTENT * 100.0));
    }
    Ok(())
}

/// `Camera` in the shader.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Camera {
    view_proj: Mat4,
    eye: Vec4,
    light: Vec4,
    forward: Vec4,
    depth: Vec4,
}

/// A perspective camera on the groom from the front right and above, then
/// zoomed and shifted in clip space so that the strands' projected bounding
/// box fills the frame with a margin.
fn camera(hair: &HairFile, aspect: f32) -> Camera {
    let points: Vec<Vec3> = hair.points.iter().map(|&p| Vec3::from(p)).collect();
    let (lo, hi) = points.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let (center, radius) = ((lo + hi) / 2.0, (hi - lo).length() / 2.0);
    let fov = 30f32.to_radians();
    let forward = -Vec3::new(0.5, 0.45, 1.0).normalize();
    let eye = center - forward * (radius / (fov / 2.0).sin());
    let dist = |p: &Vec3| (*p - eye).dot(forward);
    let (near, far) = points.iter().fold((f32::INFINITY, 0f32), |(n, f), p| (n.min(dist(p)), f.max(dist(p))));
    let proj = Mat4::perspective_rh(fov, aspect, near * 0.5, far * 1.5) * Mat4::look_at_rh(eye, center, Vec3::Y);
    let (a, b) = points.iter().fold((glam::Vec2::INFINITY, glam::Vec2::NEG_INFINITY), |(a, b), &p| {
        let ndc = proj.project_point3(p).truncate();
        (a.min(ndc), b.max(ndc))
    });
    // Catmull–Rom stays close to its points; the margin covers the overshoot.
    let scale = 1.0 / (1.1 * ((b - a) / 2.0).max_element());
    let shift = -(a + b) / 2.0 * scale;
    let fit = Mat4::from_cols(Vec4::X * scale, Vec4::Y * scale, Vec4::Z, Vec4::new(shift.x, shift.y, 0.0, 1.0));
    Camera {
        view_proj: fit * proj,
        eye: eye.extend(1.0),
        light: Vec3::new(-0.4, 0.8, 0.6).normalize().extend(0.0),
        forward: forward.extend(0.0),
        depth: Vec4::new(near, (far - near).max(f32::EPSILON), 0.0, 0.0),
    }
}

/// What to draw: a shader, its vertex buffers, and indexed primitives.
struct Draw {
    shader: &'static str,
    topology: wgpu::PrimitiveTopology,
    buffers: Vec<(wgpu::Buffer, wgpu::VertexBufferLayout<'static>)>,
    indices: wgpu::Buffer,
    count: u32,
}

/// The colour of sample `k` of a strand of `n` points whose first is
/// `first_point` (the file's, between the sample's two points), and in w
/// how far along the strand it is (0 at the root, 1 at the tip).
fn shading(hair: &HairFile, first_point: usize, n: usize, k: usize, samples: usize) -> Vec4 {
    let color = |i: usize| hair.colors.as_ref().map_or(Vec3::from(hair.default_color), |c| Vec3::from(c[first_point + i]));
    let u = k as f32 / PER_SEGMENT as f32;
    let i = (u as usize).min(n - 1);
    let rgb = color(i).lerp(color((i + 1).min(n - 1)), u - i as f32);
    rgb.extend(k as f32 / (samples - 1).max(1) as f32)
}

/// The strands as lines, from the buffers the evaluator wrote.
fn lines(device: &wgpu::Device, hair: &HairFile, table: &SegmentTable, positions: wgpu::Buffer, velocities: wgpu::Buffer) -> Draw {
    // A line list, not strips with restart indices: the GL backend ignores
    // those on Mesa and joins every tip to the next root.
    let mut indices = Vec::with_capacity(2 * table.samples);
    let mut colors = Vec::with_capacity(table.samples);
    let mut first_point = 0;
    for (c, &n) in table.curves.iter().zip(&hair.strand_points) {
        let first = c.first_sample as u32;
        indices.extend((first + 1..first + c.samples as u32).flat_map(|k| [k - 1, k]));
        colors.extend((0..c.samples).map(|k| shading(hair, first_point, n as usize, k, c.samples)));
        first_point += n as usize;
    }
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("groom lines"), contents: bytemuck::cast_slice(&indices), usage: wgpu::BufferUsages::INDEX });
    let shading_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("groom shading"), contents: bytemuck::cast_slice(&colors), usage: wgpu::BufferUsages::VERTEX });
    const POSITION: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x4];
    const VELOCITY: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![1 => Float32x4];
    const SHADING: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![2 => Float32x4];
    let layout = |attributes: &'static [wgpu::VertexAttribute]| wgpu::VertexBufferLayout { array_stride: 16, step_mode: wgpu::VertexStepMode::Vertex, attributes };
    Draw {
        shader: SHADER,
        topology: wgpu::PrimitiveTopology::LineList,
        buffers: vec![(positions, layout(&POSITION)), (velocities, layout(&VELOCITY)), (shading_buffer, layout(&SHADING))],
        count: indices.len() as u32,
        indices: index_buffer,
    }
}

/// A tube vertex: the mesh's position and normal, and the shading.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TubeVertex {
    position: [f32; 3],
    normal: [f32; 3],
    shading: [f32; 4],
}

/// The strands as tubes: each strand's frames, and the tube swept along
/// them with the file's thickness (linear between points) as diameter.
fn tubes(device: &wgpu::Device, hair: &HairFile, table: &SegmentTable, positions: &[Vec4], velocities: &[Vec4]) -> Draw {
    let mesh = Mesh::Tube { sides: TUBE_SIDES };
    let (mut vertices, mut indices) = (Vec::new(), Vec::new());
    let (mut p, mut d, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    let mut first_point = 0;
    for (c, &n) in table.curves.iter().zip(&hair.strand_points) {
        let (n, range) = (n as usize, c.first_sample..c.first_sample + c.samples);
        p.clear();
        d.clear();
        frames.clear();
        p.extend(positions[range.clone()].iter().map(|v| v.truncate()));
        d.extend(velocities[range].iter().map(|v| v.truncate()));
        rotation_minimizing_f32(&p, &d, None, false, &mut frames);
        let thickness = |k: usize| {
            let at = |i: usize| hair.thickness.as_ref().map_or(hair.default_thickness, |t| t[first_point + i]);
            let u = k as f32 / PER_SEGMENT as f32;
            let i = (u as usize).min(n - 1);
            at(i) + (at((i + 1).min(n - 1)) - at(i)) * (u - i as f32)
        };
        let base = vertices.len() as u32;
        // Cap centres share their ring's first or last sample's shading.
        let mut k = 0;
        mesh.for_each_vertex(&p, &frames, thickness, false, |v| {
            let sample = if k < c.samples * TUBE_SIDES as usize { k / TUBE_SIDES as usize } else if k == c.samples * TUBE_SIDES as usize { 0 } else { c.samples - 1 };
            vertices.push(TubeVertex { position: v.position, normal: v.normal, shading: shading(hair, first_point, n, sample, c.samples).to_array() });
            k += 1;
        });
        mesh.for_each_triangle(c.samples, false, |t| indices.extend(t.map(|i| base + i))).expect("a strand's tube fits u32 indices");
        first_point += n;
    }
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("groom tubes"), contents: bytemuck::cast_slice(&vertices), usage: wgpu::BufferUsages::VERTEX });
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("groom tube triangles"), contents: bytemuck::cast_slice(&indices), usage: wgpu::BufferUsages::INDEX });
    const TUBE: [wgpu::VertexAttribute; 3] = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
    let layout = wgpu::VertexBufferLayout { array_stride: std::mem::size_of::<TubeVertex>() as u64, step_mode: wgpu::VertexStepMode::Vertex, attributes: &TUBE };
    Draw { shader: TUBE_SHADER, topology: wgpu::PrimitiveTopology::TriangleList, buffers: vec![(vertex_buffer, layout)], count: indices.len() as u32, indices: index_buffer }
}

/// Draws `draw` and reads the picture back as RGB rows.
fn render(device: &wgpu::Device, queue: &wgpu::Queue, adapter: &wgpu::Adapter, hair: &HairFile, draw: &Draw, args: &Args) -> Result<Vec<u8>, String> {
    let (width, height) = (args.width, args.height);
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);

    let camera = camera(hair, width as f32 / height as f32);
    let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("camera"), contents: bytemuck::bytes_of(&camera), usage: wgpu::BufferUsages::UNIFORM });

    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("render_groom"), source: wgpu::ShaderSource::Wgsl(format!("{COMMON}{}", draw.shader).into()) });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("camera"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        }],
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("camera"), layout: &layout, entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform_buffer.as_entire_binding() }] });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("render_groom"), bind_group_layouts: &[Some(&layout)], immediate_size: 0 });
    let vertex_buffers: Vec<Option<wgpu::VertexBufferLayout>> = draw.buffers.iter().map(|(_, l)| Some(l.clone())).collect();
    // 4× MSAA smooths the one-pixel lines where the format allows it.
    let samples = if adapter.get_texture_format_features(COLOR).flags.sample_count_supported(4) && adapter.get_texture_format_features(DEPTH).flags.sample_count_supported(4) { 4 } else { 1 };
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("render_groom"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState { module: &module, entry_point: Some("vs"), compilation_options: Default::default(), buffers: &vertex_buffers },
        primitive: wgpu::PrimitiveState { topology: draw.topology, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState { module: &module, entry_point: Some("fs"), compilation_options: Default::default(), targets: &[Some(COLOR.into())] }),
        multiview_mask: None,
        cache: None,
    });

    let texture = |label, format, sample_count, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    use wgpu::TextureUsages as T;
    let target = texture("picture", COLOR, 1, T::RENDER_ATTACHMENT | T::COPY_SRC);
    let msaa = (samples > 1).then(|| texture("picture msaa", COLOR, samples, T::RENDER_ATTACHMENT));
    let depth = texture("depth", DEPTH, samples, T::RENDER_ATTACHMENT);
    let (target_view, depth_view) = (target.create_view(&Default::default()), depth.create_view(&Default::default()));
    let msaa_view = msaa.as_ref().map(|t| t.create_view(&Default::default()));
    // Rows of a texture copy are 256-byte aligned.
    let row = (width * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = device.create_buffer(&wgpu::BufferDescriptor { label: Some("picture readback"), size: u64::from(row * height), usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });

    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let [r, g, b] = BACKGROUND;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("groom"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: msaa_view.as_ref().unwrap_or(&target_view),
                depth_slice: None,
                resolve_target: msaa_view.as_ref().map(|_| &target_view),
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        for (slot, (buffer, _)) in draw.buffers.iter().enumerate() {
            pass.set_vertex_buffer(slot as u32, buffer.slice(..));
        }
        pass.set_index_buffer(draw.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..draw.count, 0, 0..1);
    }
    encoder.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo { buffer: &readback, layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: None } },
        wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
    );
    queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| drop(tx.send(r)));
    device.poll(wgpu::PollType::Wait { submission_index: None, timeout: Some(std::time::Duration::from_secs(60)) }).map_err(|e| format!("waiting for the GPU: {e}"))?;
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("rendering: {e}"));
    }
    rx.try_recv().map_err(|_| "the readback was never mapped".to_string())?.map_err(|e| format!("reading the picture back: {e}"))?;
    let mapped = slice.get_mapped_range().map_err(|e| format!("reading the picture back: {e}"))?;
    // RGB without the row padding; alpha is always 1.
    let pixels = mapped.chunks_exact(row as usize).flat_map(|r| r[..width as usize * 4].chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]])).collect();
    Ok(pixels)
}

fn write_png(args: &Args, rgb: &[u8]) -> Result<(), String> {
    let failed = |e: &dyn std::fmt::Display| format!("{}: {e}", args.out.display());
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| failed(&e))?;
    }
    let file = std::fs::File::create(&args.out).map_err(|e| failed(&e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), args.width, args.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = encoder.write_header().map_err(|e| failed(&e))?;
    writer.write_image_data(rgb).map_err(|e| failed(&e))?;
    writer.finish().map_err(|e| failed(&e))
}

/// The fraction of pixels that differ from the background, and the
/// fraction of the width and the height their bounding box spans.
fn measure(rgb: &[u8], width: u32, height: u32) -> (f64, [f64; 2]) {
    // The background as the sRGB target stores it.
    let srgb = BACKGROUND.map(|c| {
        let e = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        (e * 255.0).round() as i32
    });
    let (mut hair, mut lo, mut hi) = (0usize, [u32::MAX; 2], [0u32; 2]);
    for (i, p) in rgb.chunks_exact(3).enumerate() {
        if p.iter().zip(srgb).any(|(&v, b)| (i32::from(v) - b).abs() > 8) {
            hair += 1;
            let xy = [i as u32 % width, i as u32 / width];
            for k in 0..2 {
                lo[k] = lo[k].min(xy[k]);
                hi[k] = hi[k].max(xy[k]);
            }
        }
    }
    let span = |k: usize, n: u32| if hair == 0 { 0.0 } else { f64::from(hi[k] - lo[k] + 1) / f64::from(n) };
    (hair as f64 / (width as f64 * height as f64), [span(0, width), span(1, height)])
}
