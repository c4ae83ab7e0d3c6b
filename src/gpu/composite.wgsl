// Composite: L = (1 - k_r)·D + k_r·L_reflected down the layers (CONVENTIONS.md), the same
// loop as the tracer's trace_path.

// Sizes match gpu/frame.rs: MAX_LAYERS = 5 layer bindings, 64 mirrors, 512 mirror paths.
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
@group(0) @binding(1) var ids0: texture_2d<u32>;
@group(0) @binding(2) var ids1: texture_2d<u32>;
@group(0) @binding(3) var ids2: texture_2d<u32>;
@group(0) @binding(4) var ids3: texture_2d<u32>;
@group(0) @binding(5) var ids4: texture_2d<u32>;
@group(0) @binding(6) var dif0: texture_2d<u32>;
@group(0) @binding(7) var dif1: texture_2d<u32>;
@group(0) @binding(8) var dif2: texture_2d<u32>;
@group(0) @binding(9) var dif3: texture_2d<u32>;
@group(0) @binding(10) var dif4: texture_2d<u32>;
@group(0) @binding(11) var pth0: texture_2d<u32>;
@group(0) @binding(12) var pth1: texture_2d<u32>;
@group(0) @binding(13) var pth2: texture_2d<u32>;
@group(0) @binding(14) var pth3: texture_2d<u32>;
@group(0) @binding(15) var pth4: texture_2d<u32>;

fn layer_ids(k: u32, px: vec2<i32>) -> vec2<u32> {
    switch k {
        case 0u: { return textureLoad(ids0, px, 0).xy; }
        case 1u: { return textureLoad(ids1, px, 0).xy; }
        case 2u: { return textureLoad(ids2, px, 0).xy; }
        case 3u: { return textureLoad(ids3, px, 0).xy; }
        default: { return textureLoad(ids4, px, 0).xy; }
    }
}
fn layer_diffuse(k: u32, px: vec2<i32>) -> vec3<f32> {
    switch k {
        case 0u: { return bitcast<vec3<f32>>(textureLoad(dif0, px, 0).xyz); }
        case 1u: { return bitcast<vec3<f32>>(textureLoad(dif1, px, 0).xyz); }
        case 2u: { return bitcast<vec3<f32>>(textureLoad(dif2, px, 0).xyz); }
        case 3u: { return bitcast<vec3<f32>>(textureLoad(dif3, px, 0).xyz); }
        default: { return bitcast<vec3<f32>>(textureLoad(dif4, px, 0).xyz); }
    }
}
fn layer_path(k: u32, px: vec2<i32>) -> u32 {
    switch k {
        case 0u: { return textureLoad(pth0, px, 0).x; }
        case 1u: { return textureLoad(pth1, px, 0).x; }
        case 2u: { return textureLoad(pth2, px, 0).x; }
        case 3u: { return textureLoad(pth3, px, 0).x; }
        default: { return textureLoad(pth4, px, 0).x; }
    }
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<u32> {
    let px = vec2<i32>(pos.xy);
    let bg = c.background.xyz;
    var radiance = vec3<f32>(0.0);
    var weight = 1.0;
    for (var k = 0u; k <= c.params.x; k = k + 1u) {
        let ids = layer_ids(k, px);
        if (ids.x == 0u) {
            radiance += weight * bg;
            break;
        }
        let d = layer_diffuse(k, px);
        if (ids.y != 0u) {
            let m = ids.y - 1u;
            let point = c.mirrors[2u * m];
            let normal = c.mirrors[2u * m + 1u].xyz;
            let eye = c.eyes[layer_path(k, px)].xyz;
            // Only the front side reflects: the (virtual) eye must be in front of the plane.
            if (dot(eye - point.xyz, normal) > 0.0) {
                let kr = point.w;
                radiance += weight * (1.0 - kr) * d;
                weight = weight * kr;
                if (k == c.params.x) {
                    radiance += weight * bg;
                    break;
                }
                continue;
            }
        }
        radiance += weight * d;
        break;
    }
    return vec4<u32>(bitcast<vec3<u32>>(radiance), 0u);
}
