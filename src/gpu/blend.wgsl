// The mirror blend L = (1 - k)·D + k·L_reflected (docs/CONVENTIONS.md) where the raster core writes a
// layer before what its mirror shows is known: one owner for scene.wgsl and composite.wgsl, which
// frame.rs prepends it to. `k` is the surface's reflectance for the path (0: it does not
// reflect — not a mirror, or a mirror seen from behind).

// A surface composited as if its mirror showed `background`.
fn composited_over(d: vec3<f32>, k: f32, background: vec3<f32>) -> vec3<f32> {
    if (k > 0.0) {
        return (1.0 - k) * d + k * background;
    }
    return d;
}

// The direct share (1 - k)·D of a colour `composited_over` wrote.
fn direct_share(c: vec3<f32>, k: f32, background: vec3<f32>) -> vec3<f32> {
    return c - k * background;
}
