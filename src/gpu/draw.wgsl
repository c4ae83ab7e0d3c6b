// One mirror path's block (`plan::DrawUniform`), shared by the scene passes (a uniform at a
// dynamic offset) and the occlusion test (all paths' blocks as one storage array).
struct Draw {
    clip_from_world: mat4x4<f32>,
    // Keep fragments with dot(clip_plane.xyz, world) + clip_plane.w >= 0 (all when xyz = 0).
    clip_plane: vec4<f32>,
    // x: parent path, y: mirror + 1, z: this path, w: level.
    params: vec4<u32>,
    // Per mirror (4 to a vec4): its reflectance where this path's eye is in front of it, else 0.
    mirror_reflectance: array<vec4<f32>, 16>,
    background: vec4<f32>,
    // The path's scissor (x, y, width, height).
    scissor: vec4<u32>,
    _pad: array<vec4<f32>, 8>,
};
