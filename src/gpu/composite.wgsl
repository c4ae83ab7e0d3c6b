// Composite: L = (1 - k_r)·D + k_r·L_reflected down the layers (docs/CONVENTIONS.md), the same
// loop as the tracer's trace_path.
//
// A template: gpu/frame.rs appends one binding pair and one LAYER step per ID layer of the
// frame's depth. Unrolled with direct texture bindings because CPU drivers (llvmpipe) run
// fragment control flow masked: a loop over a `switch` of 15 textures executed every load for
// every pixel.

struct Composite {
    background: vec4<f32>,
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
// `dk`: the diffuse component and the reflectance (0 where the surface does not reflect: not a
// mirror, or a mirror seen from behind), as f32 bits.
fn step(a: Accum, id: u32, dk: vec4<u32>) -> Accum {
    var r = a;
    if (r.done) {
        return r;
    }
    if (id == 0u) {
        r.radiance += r.weight * c.background.xyz;
        r.done = true;
        return r;
    }
    let d = bitcast<vec3<f32>>(dk.xyz);
    let k = bitcast<f32>(dk.w);
    if (k > 0.0) {
        r.radiance += r.weight * (1.0 - k) * d;
        r.weight = r.weight * k;
        return r;
    }
    r.radiance += r.weight * d;
    r.done = true;
    return r;
}

// Layer 0 as the direct pass wrote it: `composited_over` the background (blend.wgsl).
fn step_composited(a: Accum, id: u32, ck: vec4<u32>) -> Accum {
    var r = a;
    if (id == 0u) {
        r.radiance = c.background.xyz;
        r.done = true;
        return r;
    }
    let color = bitcast<vec3<f32>>(ck.xyz);
    let k = bitcast<f32>(ck.w);
    r.radiance = color;
    if (k > 0.0) {
        r.radiance = direct_share(color, k, c.background.xyz);
        r.weight = k;
        return r;
    }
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
