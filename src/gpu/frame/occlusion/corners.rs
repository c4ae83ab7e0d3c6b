//! The positions the occlusion test's per-triangle check reads: every corner of every triangle
//! quantised to one word in its cluster's box (11, 11 and 10 bits), a triangle's three words one
//! `Rgba32Uint` texel, in index-buffer order (texel `t` is the triangle at index `3t`).
//!
//! Why: a CPU driver loads a storage buffer lane by lane, about 20 cycles a word, and the check
//! used to read 12 words a triangle (3 indices, 9 coordinates): most of the selection's time on
//! a million triangles. A texel fetch is one vector gather for all lanes, and one fetch a
//! triangle costs less than one a corner (benches/README.md, "quantised corners").
//!
//! The check stays conservative: each corner is known to within `radius` of its dequantised
//! position, and the shader widens the corner's clip-space position by that box (linear, so
//! exactly) before it projects it.

use glam::Vec3;
use wgpu::util::DeviceExt;

use crate::error::Error;
use crate::gpu::chunks::Chunk;
use crate::gpu::context::GpuContext;

/// Steps per axis of a cluster's box: x and y get 11 bits, z 10.
const LEVELS: [u32; 3] = [(1 << 11) - 1, (1 << 11) - 1, (1 << 10) - 1];
const SHIFTS: [u32; 3] = [0, 11, 22];

/// How a cluster's corners are quantised: `lo + q * step`, true to within `radius` per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantization {
    pub lo: Vec3,
    pub step: Vec3,
    pub radius: Vec3,
}

impl Quantization {
    pub fn of(chunk: &Chunk) -> Quantization {
        let (lo, hi) = (chunk.bounds.min, chunk.bounds.max);
        if !(lo.cmple(hi).all()) {
            // An empty cluster: nothing is read.
            return Quantization { lo: Vec3::ZERO, step: Vec3::ZERO, radius: Vec3::ZERO };
        }
        let levels = Vec3::new(LEVELS[0] as f32, LEVELS[1] as f32, LEVELS[2] as f32);
        let step = (hi - lo) / levels;
        // Half a step from rounding to the nearest level, and the f32 rounding of `lo + q *
        // step` in the shader (fused or not): under one ulp of the product and one of the sum,
        // each at most 2^-24 of its magnitude; 2^-22 leaves a factor of two over both.
        let magnitude = lo.abs().max(hi.abs()) + (hi - lo);
        let radius = step * 0.5 + magnitude * f32::powi(2.0, -22) + Vec3::splat(f32::MIN_POSITIVE);
        Quantization { lo, step, radius }
    }

    /// The word of `p` (inside the box).
    pub fn word(&self, p: Vec3) -> u32 {
        let mut word = 0;
        for axis in 0..3 {
            let q = if self.step[axis] > 0.0 {
                ((f64::from(p[axis]) - f64::from(self.lo[axis])) / f64::from(self.step[axis])).round()
            } else {
                0.0
            };
            word |= (q.clamp(0.0, f64::from(LEVELS[axis])) as u32) << SHIFTS[axis];
        }
        word
    }

    /// The point a word stands for, computed as the shader does.
    pub fn point(&self, word: u32) -> Vec3 {
        let q =
            Vec3::new((word & LEVELS[0]) as f32, ((word >> SHIFTS[1]) & LEVELS[1]) as f32, (word >> SHIFTS[2]) as f32);
        self.lo + q * self.step
    }
}

/// Texels per row of the corner texture (`corners` in occlusion.wgsl): triangle `t` is texel
/// (t % ROW, t / ROW).
const ROW: u32 = 1 << 12; // CORNER_ROW_BITS in occlusion.wgsl

/// The corner texture's rows for `triangles`, if the adapter can hold them.
fn rows(triangles: usize, max_dimension: u32) -> Option<u32> {
    let rows = u32::try_from(triangles.div_ceil(ROW as usize).max(1)).ok()?;
    (rows <= max_dimension && ROW <= max_dimension).then_some(rows)
}

/// The corner texture of the scene whose clusters are `chunks` over `indices`; `None` where it
/// would not fit the adapter (the frame then has no occlusion test: [`too_large`] says why).
pub fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    chunks: &[Chunk],
    indices: &[u32],
    position: impl Fn(u32) -> Vec3,
) -> Option<wgpu::TextureView> {
    let rows = rows(indices.len() / 3, device.limits().max_texture_dimension_2d)?;
    let mut texels = corner_texels(chunks, indices, position);
    texels.resize((ROW * rows) as usize, [0; 4]);
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("occlusion corners"),
            size: wgpu::Extent3d { width: ROW, height: rows, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&texels),
    );
    Some(texture.create_view(&wgpu::TextureViewDescriptor::default()))
}

/// Why a scene of `triangles` has no corner texture on `ctx`'s adapter.
pub fn too_large(triangles: u32, ctx: &GpuContext) -> Error {
    Error::Gpu(format!(
        "{triangles} triangles: the occlusion test's corner texture ({ROW} triangles a row) would exceed '{}''s {} texels a side",
        ctx.report.name,
        ctx.device.limits().max_texture_dimension_2d
    ))
}

/// One texel per triangle of `indices`: its corners' words in the box of the chunk holding it
/// (zeros outside every chunk; the fourth word is unused). O(indices), once per renderer.
pub fn corner_texels(chunks: &[Chunk], indices: &[u32], position: impl Fn(u32) -> Vec3) -> Vec<[u32; 4]> {
    let mut texels = vec![[0; 4]; indices.len() / 3];
    for chunk in chunks {
        let q = Quantization::of(chunk);
        let first = chunk.first_index as usize;
        let range = first / 3..(first + chunk.index_count as usize) / 3;
        for (texel, corners) in
            texels[range.clone()].iter_mut().zip(indices[3 * range.start..3 * range.end].chunks_exact(3))
        {
            for (word, &index) in texel.iter_mut().zip(corners) {
                *word = q.word(position(index));
            }
        }
    }
    texels
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(lo: Vec3, hi: Vec3) -> Chunk {
        Chunk {
            first_index: 0,
            index_count: 0,
            bounds: crate::geometry::Aabb { min: lo, max: hi },
            polygons: 0,
            mirror: None,
        }
    }

    #[test]
    fn every_corner_lies_within_its_radius() {
        // Far from the origin, thin on one axis and flat on another: the rounding terms matter.
        let boxes = [
            (Vec3::new(-3.0, 0.5, 2.0), Vec3::new(7.0, 0.6, 2.0)),
            (Vec3::new(1.0e4, -2.0e4, 3.0e4), Vec3::new(1.0e4 + 0.37, -2.0e4 + 5.0, 3.0e4 + 0.001)),
            (Vec3::splat(-1.0e-3), Vec3::splat(1.0e-3)),
        ];
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for (lo, hi) in boxes {
            let q = Quantization::of(&chunk(lo, hi));
            for _ in 0..20_000 {
                let t = Vec3::new(unit(), unit(), unit());
                let p = (lo + (hi - lo) * t).clamp(lo, hi);
                let back = q.point(q.word(p));
                let error = (back - p).abs();
                assert!(error.cmple(q.radius).all(), "{p} -> {back}: error {error} over radius {}", q.radius);
            }
            // The radius is not slack: at most a step over half a step.
            assert!((q.radius - q.step * 0.5).cmple(q.step.max(Vec3::splat(1e-2))).all());
        }
    }

    #[test]
    fn the_texture_holds_every_triangle_or_is_refused() {
        assert_eq!(rows(0, 16_384), Some(1));
        assert_eq!(rows(4096, 16_384), Some(1));
        assert_eq!(rows(4097, 16_384), Some(2));
        assert_eq!(rows(4096 * 16_384, 16_384), Some(16_384));
        assert_eq!(rows(4096 * 16_384 + 1, 16_384), None);
        assert_eq!(rows(1, 2048), None, "a row is 4096 texels wide");
    }

    #[test]
    fn words_follow_the_index_buffer() {
        let positions = [Vec3::ZERO, Vec3::ONE, Vec3::new(0.5, 0.25, 1.0)];
        let chunks = [Chunk { first_index: 3, index_count: 3, ..chunk(Vec3::ZERO, Vec3::ONE) }];
        let texels = corner_texels(&chunks, &[0, 1, 2, 2, 1, 0], |v| positions[v as usize]);
        assert_eq!(texels[0], [0; 4], "outside every chunk");
        let q = Quantization::of(&chunks[0]);
        // 0.5 and 0.25 of 2047 steps round to 1024 and 512; 1 of 1023 is the last z level.
        assert_eq!(texels[1][0], 1024 | 512 << 11 | 1023 << 22);
        for (word, index) in texels[1].iter().zip([2, 1, 0]) {
            assert!((q.point(*word) - positions[index]).abs().cmple(q.radius).all());
        }
        assert_eq!(texels[1][2..], [0, 0]);
    }
}
