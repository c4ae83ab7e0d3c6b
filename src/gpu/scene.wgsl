// Scene pass: writes (polygon id, mirror + 1) and the interpolated diffuse component, for the
// direct view or a view through a chain of mirrors (clip_from_world includes the reflections).

// `Draw`: draw.wgsl, prepended.

@group(0) @binding(0) var<uniform> draw: Draw;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) diffuse: vec3<f32>,
    @location(2) @interpolate(flat) ids: vec2<u32>,
    @location(3) @interpolate(flat) reflectance: f32,
    // Clip z and w, interpolated perspective-correct: their ratio is the fragment's depth, for
    // the entry points that write it themselves (the `_exact` ones, chosen on GL).
    @location(4) clip_zw: vec2<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) diffuse: vec3<f32>, @location(2) ids: vec2<u32>) -> VsOut {
    return scene_vertex(position, diffuse, ids);
}

fn scene_vertex(position: vec3<f32>, diffuse: vec3<f32>, ids: vec2<u32>) -> VsOut {
    var out: VsOut;
    out.position = draw.clip_from_world * vec4<f32>(position, 1.0);
    out.clip_zw = out.position.zw;
    out.world = position;
    out.diffuse = diffuse;
    out.ids = ids;
    // Decided per path and mirror on the CPU, so the composite needs no mirror table.
    out.reflectance = 0.0;
    if (ids.y != 0u) {
        let m = ids.y - 1u;
        out.reflectance = draw.mirror_reflectance[m / 4u][m % 4u];
    }
    return out;
}

// The diffuse component and the surface's reflectance (0: does not reflect) travel as f32 bits
// in an integer target: 32-bit float targets are not renderable on the GL backend, integer
// ones are everywhere, and nothing is rounded.
struct FsOut {
    @location(0) ids: vec2<u32>,
    @location(1) diffuse: vec4<u32>,
};

// Only what lies beyond the mirror plane is seen in the mirror (the tracer's rule). A mirror
// never sees itself (the tracer skips its polygons too): exact, where the plane test alone is
// at the mercy of rounding far from the origin.
fn outside_mirror_view(in: VsOut) -> bool {
    return dot(draw.clip_plane.xyz, in.world) + draw.clip_plane.w < 0.0 || (draw.params.y != 0u && in.ids.y == draw.params.y);
}

fn reflected(in: VsOut) -> FsOut {
    var out: FsOut;
    out.ids = in.ids;
    out.diffuse = bitcast<vec4<u32>>(vec4<f32>(in.diffuse, in.reflectance));
    return out;
}

// Clipped by `discard`, where the adapter has no clip distances (scene_clip_distances.wgsl).
@fragment
fn fs_main(in: VsOut) -> FsOut {
    if (outside_mirror_view(in)) {
        discard;
    }
    return reflected(in);
}

// The direct view: nothing to clip, and no `discard`, so early depth testing stays on. Layer 0
// is written composited, so that pixels seeing no mirror need no composite pass.
@fragment
fn fs_direct(in: VsOut) -> FsOut {
    return direct(in);
}

fn direct(in: VsOut) -> FsOut {
    var out: FsOut;
    out.ids = in.ids;
    out.diffuse = bitcast<vec4<u32>>(vec4<f32>(composited_over(in.diffuse, in.reflectance, draw.background.xyz), in.reflectance));
    return out;
}

// The last layer of a one-bounce frame, composited in place into the frame's colour: layer 0
// holds c = (1 - k)·D + k·background with its reflectance k, so the pixel becomes
// c - k·background + k·(this surface composited). (The nearest fragment writes last.)
@group(1) @binding(2) var layer0: texture_2d<u32>;

@fragment
fn fs_in_place(in: VsOut) -> FsOut {
    if (outside_mirror_view(in)) {
        discard;
    }
    return in_place(in);
}

fn in_place(in: VsOut) -> FsOut {
    let ck = textureLoad(layer0, vec2<i32>(in.position.xy), 0);
    let c = bitcast<vec3<f32>>(ck.xyz);
    let k = bitcast<f32>(ck.w);
    var out: FsOut;
    out.ids = in.ids;
    let background = draw.background.xyz;
    out.diffuse = bitcast<vec4<u32>>(vec4<f32>(direct_share(c, k, background) + k * composited_over(in.diffuse, in.reflectance, background), k));
    return out;
}

// The same passes writing their own depth, z / w of the interpolated clip position: on GL, wgpu's
// GLSL rewrites the vertex's clip z as 2z - w, and near -1 a float keeps only 24 bits of the small
// reversed-Z depths, so the depth test would resolve only what a 24-bit fixed-point buffer does.
// Where the adapter needs them (AdapterReport::exact_depth): the early depth test is lost.
struct FsOutDepth {
    @location(0) ids: vec2<u32>,
    @location(1) diffuse: vec4<u32>,
    @builtin(frag_depth) depth: f32,
};

fn with_depth(out: FsOut, in: VsOut) -> FsOutDepth {
    return FsOutDepth(out.ids, out.diffuse, in.clip_zw.x / in.clip_zw.y);
}

@fragment
fn fs_direct_exact(in: VsOut) -> FsOutDepth {
    return with_depth(direct(in), in);
}

@fragment
fn fs_main_exact(in: VsOut) -> FsOutDepth {
    if (outside_mirror_view(in)) {
        discard;
    }
    return with_depth(reflected(in), in);
}

@fragment
fn fs_in_place_exact(in: VsOut) -> FsOutDepth {
    if (outside_mirror_view(in)) {
        discard;
    }
    return with_depth(in_place(in), in);
}

// Full-screen triangle for the mark and composite passes.
@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// Occlusion frames, reflected levels: the pixels no path of the level draws (stencil 0) get the
// nearest depth before the level's first scene pass, so its depth pyramid holds them as
// occluders (a path cannot draw there anyway). Nothing is written but depth.
@vertex
fn vs_fullscreen_near(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 1.0, 1.0);
}

@fragment
fn fs_depth_only() -> FsOut {
    return FsOut(vec2<u32>(0u), vec4<u32>(0u));
}

// Mark pass: the pixels of layer k-1 that show mirror `draw.params.y - 1` under path
// `draw.params.x` get this path's id (colour) and its stencil reference.
@group(1) @binding(0) var prev_ids: texture_2d<u32>;
@group(1) @binding(1) var prev_path: texture_2d<u32>;

@fragment
fn fs_mark(@builtin(position) pos: vec4<f32>) -> @location(0) u32 {
    let px = vec2<i32>(pos.xy);
    let ids = textureLoad(prev_ids, px, 0).xy;
    // Layer 0 is the direct view (path 0) everywhere: its path target is never written.
    let path = select(textureLoad(prev_path, px, 0).x, 0u, draw.params.w == 1u);
    if (path != draw.params.x || ids.y != draw.params.y || ids.x == 0u) {
        discard;
    }
    return draw.params.z;
}
