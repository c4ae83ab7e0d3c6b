// Composite: L = (1 - k_r)·D + k_r·L_reflected down the layers (CONVENTIONS.md), the same
// loop as the tracer's trace_path.
//
// A template: gpu/frame.rs appends one binding triple and one LAYER block per ID layer of the
// frame's depth. Unrolled with direct texture bindings because CPU drivers (llvmpipe) run
// fragment control flow masked: a loop over a `switch` of 15 textures executed every load for
// every pixel.

// Sizes match gpu/frame.rs: 64 mirrors, 512 mirror paths.
struct Composite {
    background: vec4<f32>,
    // x: max depth, y: mirror count, z: path count.
    params: vec4<u32>,
    // Per mirror: (point.xyz, reflectance), (normal.xyz, 0).
    mirrors: array<vec4<f32>, 128>,
    // Per path: the virtual eye (the eye mirrored through the path's mirrors).
    eyes: array<vec4<f32>, 512>,
};

@group(0) @binding(0) var<uniform> c: Composite;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

struct Accum {
    radiance: vec3<f32>,
    weight: f32,
    done: bool,
};

// One layer's step; `done` once a non-reflecting surface or the background is reached.
fn step(a: Accum, ids: vec2<u32>, d: vec3<f32>, path: u32) -> Accum {
    var r = a;
    if (r.done) {
        return r;
    }
    if (ids.x == 0u) {
        r.radiance += r.weight * c.background.xyz;
        r.done = true;
        return r;
    }
    if (ids.y != 0u) {
        let m = ids.y - 1u;
        let point = c.mirrors[2u * m];
        let normal = c.mirrors[2u * m + 1u].xyz;
        // Only the front side reflects: the (virtual) eye must be in front of the plane.
        if (dot(c.eyes[path].xyz - point.xyz, normal) > 0.0) {
            r.radiance += r.weight * (1.0 - point.w) * d;
            r.weight = r.weight * point.w;
            return r;
        }
    }
    r.radiance += r.weight * d;
    r.done = true;
    return r;
}

//@BINDINGS

@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<u32> {
    let px = vec2<i32>(pos.xy);
    var a = Accum(vec3<f32>(0.0), 1.0, false);
//@LAYERS
    // Past the deepest layer a reflection sees the background.
    if (!a.done) {
        a.radiance += a.weight * c.background.xyz;
    }
    return vec4<u32>(bitcast<vec3<u32>>(a.radiance), 0u);
}
