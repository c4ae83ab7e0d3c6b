// Scene pass: writes (polygon id, mirror + 1) and the interpolated diffuse component, for the
// direct view or a view through a chain of mirrors (clip_from_world includes the reflections).

struct Draw {
    clip_from_world: mat4x4<f32>,
    // Keep fragments with dot(clip_plane.xyz, world) + clip_plane.w >= 0 (all when xyz = 0).
    clip_plane: vec4<f32>,
    // x: parent path, y: mirror + 1, z: this path, w: level.
    params: vec4<u32>,
};

@group(0) @binding(0) var<uniform> draw: Draw;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) diffuse: vec3<f32>,
    @location(2) @interpolate(flat) ids: vec2<u32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) diffuse: vec3<f32>, @location(2) ids: vec2<u32>) -> VsOut {
    var out: VsOut;
    out.position = draw.clip_from_world * vec4<f32>(position, 1.0);
    out.world = position;
    out.diffuse = diffuse;
    out.ids = ids;
    return out;
}

// The diffuse component travels as f32 bits in an integer target: 32-bit float targets are
// not renderable on the GL backend, integer ones are everywhere, and nothing is rounded.
struct FsOut {
    @location(0) ids: vec2<u32>,
    @location(1) diffuse: vec4<u32>,
};

@fragment
fn fs_main(in: VsOut) -> FsOut {
    // Only what lies beyond the mirror plane is seen in the mirror (the tracer's rule).
    // A mirror never sees itself (the tracer skips its polygons too): exact, where the plane
    // test alone is at the mercy of rounding far from the origin.
    if (dot(draw.clip_plane.xyz, in.world) + draw.clip_plane.w < 0.0 || (draw.params.y != 0u && in.ids.y == draw.params.y)) {
        discard;
    }
    var out: FsOut;
    out.ids = in.ids;
    out.diffuse = vec4<u32>(bitcast<vec3<u32>>(in.diffuse), 0u);
    return out;
}

// The direct view: nothing to clip, and no `discard`, so early depth testing stays on.
@fragment
fn fs_direct(in: VsOut) -> FsOut {
    var out: FsOut;
    out.ids = in.ids;
    out.diffuse = vec4<u32>(bitcast<vec3<u32>>(in.diffuse), 0u);
    return out;
}

// Full-screen triangle for the mark and composite passes.
@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// Mark pass: the pixels of layer k-1 that show mirror `draw.params.y - 1` under path
// `draw.params.x` get this path's id (colour) and its stencil reference.
@group(1) @binding(0) var prev_ids: texture_2d<u32>;
@group(1) @binding(1) var prev_path: texture_2d<u32>;

@fragment
fn fs_mark(@builtin(position) pos: vec4<f32>) -> @location(0) u32 {
    let px = vec2<i32>(pos.xy);
    let ids = textureLoad(prev_ids, px, 0).xy;
    let path = textureLoad(prev_path, px, 0).x;
    if (path != draw.params.x || ids.y != draw.params.y || ids.x == 0u) {
        discard;
    }
    return draw.params.z;
}
