// The bake's ID buffer (docs/METHOD.md §2–§4): every fragment writes its polygon id; a mirror
// polygon seen from its front side writes its mirror cell's id instead (the rule of
// `pvs::MirrorLayout::cell_at`), from a table holding per mirror the rectangle origin,
// u/|u|², v/|v|² and the normal.

struct Draw {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    // x: mirror index + 1 whose polygons are left out (0: none).
    params: vec4<u32>,
};
struct Mirrors {
    // x: the first mirror-cell id, y: mirror cells per mirror side.
    params: vec4<u32>,
    rects: array<vec4<f32>, 256>,
};
@group(0) @binding(0) var<uniform> draw: Draw;
@group(0) @binding(1) var<uniform> mirrors: Mirrors;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) id: vec2<u32>,
};

@vertex fn vs_main(@location(0) p: vec3<f32>, @location(1) id: vec2<u32>) -> VsOut {
    var o: VsOut;
    o.position = draw.clip_from_world * vec4<f32>(p, 1.0);
    o.world = p;
    o.id = id;
    return o;
}

@fragment fn fs_main(in: VsOut) -> @location(0) u32 {
    if (draw.params.x != 0u && in.id.y == draw.params.x) { discard; }
    if (in.id.y == 0u) { return in.id.x; }
    let m = in.id.y - 1u;
    let origin = mirrors.rects[4u * m].xyz;
    let normal = mirrors.rects[4u * m + 3u].xyz;
    if (dot(draw.eye.xyz - origin, normal) <= 0.0) { return in.id.x; }
    let n = mirrors.params.y;
    let d = in.world - origin;
    let s = dot(d, mirrors.rects[4u * m + 1u].xyz);
    let t = dot(d, mirrors.rects[4u * m + 2u].xyz);
    let i = u32(clamp(floor(s * f32(n)), 0.0, f32(n - 1u)));
    let j = u32(clamp(floor(t * f32(n)), 0.0, f32(n - 1u)));
    return mirrors.params.x + m * n * n + j * n + i;
}
