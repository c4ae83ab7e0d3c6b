//! Reading an occlusion frame back: what its two phases drew (the statistics), which clusters
//! (for `verify`'s judgement of false culls) and its depth pyramid (for probes).

use super::{pyramid_levels, pyramid_texels, Occlusion, OcclusionCounts, MASK_WORDS, RECORD_BYTES, RECORD_WORDS};
use std::collections::BTreeSet;

use crate::error::{Error, Result};
use crate::gpu::context::GpuContext;
use crate::gpu::upload::PolygonStarts;

/// A MAP_READ copy of the first `bytes` of `source`, read back.
fn copy_back(ctx: &GpuContext, source: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>> {
    let bytes = bytes.max(4);
    let read = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("occlusion read"),
        size: bytes,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(source, 0, &read, 0, bytes.min(source.size()));
    ctx.queue.submit([enc.finish()]);
    crate::gpu::readback::read_buffer(ctx, &read, bytes)
}

/// One level's polygons drawn through the occlusion test (one triangle of them or more): (last
/// mirror of the path, polygon id), `None` for the direct view.
pub type DrawnPolygons = BTreeSet<(Option<usize>, u32)>;

/// (path, polygons, triangles) one path drew through the occlusion test.
pub type PathDrawn = (usize, u64, u64);

impl Occlusion {
    /// The last frame's depth pyramid (of its deepest level with candidates), level by level.
    pub fn read_pyramid(&self, ctx: &GpuContext, size: (u32, u32)) -> Result<Vec<Vec<f32>>> {
        let pyramid = self.pyramid.as_ref().ok_or_else(|| Error::Gpu("no pyramid built".into()))?;
        let data = copy_back(ctx, pyramid, pyramid_texels(size) * 4)?;
        let texels: &[f32] = bytemuck::cast_slice(&data);
        let mut levels = Vec::new();
        let mut at = 0;
        for k in 0..pyramid_levels(size) {
            let n = (size.0.div_ceil(1 << k) * size.1.div_ceil(1 << k)) as usize;
            levels.push(texels[at..at + n].to_vec());
            at += n;
        }
        Ok(levels)
    }

    /// Per level, the (last mirror of the path, polygon id) pairs of the triangles the last
    /// frame's two phases drew (`None`: the direct view): what a check needs to tell a false cull
    /// (a visible triangle not drawn) from a tie between coplanar polygons drawn in another order.
    /// Reads the frame's work buffer back.
    pub fn read_drawn(&self, ctx: &GpuContext, polygon_starts: &PolygonStarts) -> Result<Vec<DrawnPolygons>> {
        let Some(work) = self.work.as_ref() else { return Ok(Vec::new()) };
        let end = self.frame.levels.iter().map(|l| l.masks_at[1] + MASK_WORDS * l.candidates.len() as u32).max();
        let data = copy_back(ctx, work, end.unwrap_or(0) as u64 * 4)?;
        let words: &[u32] = bytemuck::cast_slice(&data);
        let mut levels = Vec::new();
        for lw in &self.frame.levels {
            let mut drawn = DrawnPolygons::new();
            for (i, &packed) in lw.candidates.iter().enumerate() {
                let mirror = lw.segment_mirrors[(packed >> 24) as usize];
                let (first_index, index_count) = self.runs[(packed & 0xff_ffff) as usize];
                for (&offsets, &masks) in lw.offsets_at.iter().zip(&lw.masks_at) {
                    let (at, mask) = (offsets as usize + i, masks as usize + (MASK_WORDS as usize) * i);
                    if words[at + 1] == words[at] {
                        continue;
                    }
                    for t in (0..index_count / 3).filter(|&t| words[mask + t as usize / 32] & (1 << (t % 32)) != 0) {
                        drawn.insert((mirror, polygon_starts.polygon_at(first_index + 3 * t)));
                    }
                }
            }
            levels.push(drawn);
        }
        Ok(levels)
    }

    /// Per level, what the last frame's two phases drew (after its submission completed), and
    /// per path with candidates: (path, polygons, triangles) drawn through the test.
    pub fn read_counts(&self, ctx: &GpuContext) -> Result<(Vec<OcclusionCounts>, Vec<PathDrawn>)> {
        let mut counts: Vec<OcclusionCounts> = self
            .frame
            .levels
            .iter()
            .map(|l| OcclusionCounts { candidates: l.candidates.len() as u64, ..Default::default() })
            .collect();
        let mut per_path = Vec::new();
        if self.frame.records == 0 {
            return Ok((counts, per_path));
        }
        let bytes = self.frame.records as u64 * RECORD_BYTES;
        let words = crate::gpu::readback::read_buffer(ctx, self.records_read.as_ref().expect("prepared"), bytes)?;
        let words: &[u32] = bytemuck::cast_slice(&words);
        let record = |r: usize| &words[r * RECORD_WORDS as usize..(r + 1) * RECORD_WORDS as usize];
        for (lw, c) in self.frame.levels.iter().zip(&mut counts) {
            let n = lw.segments.len();
            for (g, segment) in lw.segments.iter().enumerate() {
                // Phase 1's record of the segment, then phase 2's.
                let (mut polygons, mut triangles) = (0, 0);
                for r in [lw.records_at as usize + g, lw.records_at as usize + n + g] {
                    let rec = record(r);
                    triangles += rec[0] as u64 / 3;
                    polygons += rec[5] as u64;
                    c.clusters_drawn += rec[6] as u64;
                    c.triangles_of_clusters += rec[7] as u64;
                    c.triangles_tested += rec[8] as u64;
                }
                c.triangles += triangles;
                c.polygons += polygons;
                per_path.push((segment[2] as usize, polygons, triangles));
            }
        }
        Ok((counts, per_path))
    }
}
