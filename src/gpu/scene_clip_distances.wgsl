// The reflected passes clipped by clip distances instead of `discard`, appended to scene.wgsl
// (after `enable clip_distances;`) where the adapter has them: a fragment shader without
// `discard` keeps the stencil test early, so fragments outside the mirror cost nothing (CPU
// drivers shade every covered fragment of a discarding shader before testing it).

// VsOut plus the clip distances: entry-point IO structs cannot nest, and the builtin exists only
// where `clip_distances` is enabled, so the fields are repeated here.
struct VsClipped {
    @builtin(position) position: vec4<f32>,
    @builtin(clip_distances) clip: array<f32, 2>,
    @location(0) world: vec3<f32>,
    @location(1) diffuse: vec3<f32>,
    @location(2) @interpolate(flat) ids: vec2<u32>,
    @location(3) @interpolate(flat) reflectance: f32,
    @location(4) clip_zw: vec2<f32>,
};

@vertex
fn vs_clipped(@location(0) position: vec3<f32>, @location(1) diffuse: vec3<f32>, @location(2) ids: vec2<u32>) -> VsClipped {
    let v = scene_vertex(position, diffuse, ids);
    var out: VsClipped;
    out.position = v.position;
    out.world = v.world;
    out.diffuse = v.diffuse;
    out.ids = v.ids;
    out.reflectance = v.reflectance;
    out.clip_zw = v.clip_zw;
    // `outside_mirror_view` as clip distances: the plane distance is affine in the world
    // position, so interpolating it per vertex gives the fragment test's value; the mirror's
    // own triangles (all three vertices carry its index) are clipped whole.
    out.clip[0] = dot(draw.clip_plane.xyz, position) + draw.clip_plane.w;
    out.clip[1] = select(1.0, -1.0, draw.params.y != 0u && ids.y == draw.params.y);
    return out;
}

@fragment
fn fs_clipped(in: VsOut) -> FsOut {
    return reflected(in);
}

@fragment
fn fs_clipped_in_place(in: VsOut) -> FsOut {
    return in_place(in);
}

@fragment
fn fs_clipped_exact(in: VsOut) -> FsOutDepth {
    return with_depth(reflected(in), in);
}

@fragment
fn fs_clipped_in_place_exact(in: VsOut) -> FsOutDepth {
    return with_depth(in_place(in), in);
}
