//! Where the bake's ID images come from: one trait, two implementations that compute the same
//! function — the GPU ID pass ([`crate::gpu::IdPass`]: original polygons, batched) and one ray
//! per pixel centre through the same off-axis frustum (the tracer's BVH) — and the choice
//! between them. The ray source is also the reference for the bake's own speed.

use rayon::prelude::*;

use crate::error::Result;
use crate::geometry::OffAxisFrustum;
use crate::gpu::{GpuContext, IdPass};
use crate::pvs::{MirrorLayout, SourceName};
use crate::scene::NO_MIRROR;
use crate::world::World;

/// Renders the bake asks for in one call: the sampling loop checks convergence between calls,
/// so this is part of what the bake computes (both sources get the same batches); the GPU
/// pass draws up to [`crate::gpu::id_pass::GPU_BATCH`] of them into one atlas.
pub const RENDERS_PER_CALL: usize = 24;

pub trait IdSource {
    fn name(&self) -> SourceName;
    /// The ID image (row-major from the top row, polygon ids, 0 = nothing) of each frustum.
    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>>;
    /// [`IdSource::render_batch`] where only the texels `masks` marks `true` matter (`None`:
    /// all of them); every other texel reads 0. The ray source traces only the marked ones, the
    /// GPU renders whole images and clears the rest: the same images either way.
    fn render_batch_masked(&mut self, frusta: &[OffAxisFrustum], masks: &[Option<Vec<bool>>]) -> Result<Vec<Vec<u32>>> {
        let mut images = self.render_batch(frusta)?;
        for (img, mask) in images.iter_mut().zip(masks) {
            if let Some(mask) = mask {
                img.iter_mut().zip(mask).filter(|(_, &on)| !on).for_each(|(id, _)| *id = 0);
            }
        }
        Ok(images)
    }
    /// Leave this mirror's polygons out of the following renders (map G renders through a
    /// mirror's own rectangle; docs/METHOD.md §3 excludes the mirror itself).
    fn set_skip_mirror(&mut self, mirror: Option<u32>);
}

/// Which ID source a bake asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceChoice {
    /// GPU ID buffers (wgpu).
    Gpu,
    /// One ray per pixel centre (the tracer's BVH).
    Ray,
    /// `gpu` on a hardware adapter, `ray` on a CPU one (lavapipe/llvmpipe), where rays were
    /// measured 2.1× faster (benches/README.md).
    Auto,
}

crate::util::named_enum!(SourceChoice { Gpu => "gpu", Ray => "ray", Auto => "auto" });

/// One ray per pixel centre, first hit at or beyond the near plane; a mirror seen from its
/// front side shows its mirror-cell id.
pub struct RayIdSource<'w> {
    pub world: &'w World,
    pub mirrors: MirrorLayout,
    skip: u32,
}

impl<'w> RayIdSource<'w> {
    pub fn new(world: &'w World, mirrors: MirrorLayout) -> Self {
        RayIdSource { world, mirrors, skip: NO_MIRROR }
    }
}

impl IdSource for RayIdSource<'_> {
    fn name(&self) -> SourceName {
        SourceName::Ray
    }

    fn set_skip_mirror(&mut self, mirror: Option<u32>) {
        self.skip = mirror.unwrap_or(NO_MIRROR);
    }

    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        self.render_batch_masked(frusta, &vec![None; frusta.len()])
    }

    fn render_batch_masked(&mut self, frusta: &[OffAxisFrustum], masks: &[Option<Vec<bool>>]) -> Result<Vec<Vec<u32>>> {
        Ok(frusta
            .iter()
            .zip(masks)
            .map(|(f, mask)| {
                (0..f.width * f.height)
                    .into_par_iter()
                    .map(|i| {
                        if mask.as_ref().is_some_and(|m| !m[i as usize]) {
                            return 0;
                        }
                        let r = f.pixel_ray(i % f.width, i / f.width);
                        ray_id(self.world, &self.mirrors, self.skip, &r, f.near_t(&r))
                    })
                    .collect()
            })
            .collect())
    }
}

/// What an ID image shows along `r` (first hit at or beyond `tmin`, mirror `skip` left out):
/// the polygon id, a mirror seen from its front side as its mirror-cell id, 0 for nothing.
pub(crate) fn ray_id(world: &World, layout: &MirrorLayout, skip: u32, r: &crate::geometry::Ray, tmin: f32) -> u32 {
    let Some(h) = world.bvh.closest_hit(r.origin, r.dir, tmin, f32::INFINITY, skip) else {
        return 0;
    };
    let scene = &world.scene;
    match scene.mirror_of(h.polygon) {
        Some(m) if r.dir.dot(scene.mirrors[m].plane.normal) < 0.0 => {
            layout.cell_id(layout.cell_at(&scene.mirrors[m], m as u32, r.origin + r.dir * h.t))
        }
        _ => h.polygon.0,
    }
}

impl IdSource for IdPass {
    fn name(&self) -> SourceName {
        SourceName::Gpu
    }

    fn set_skip_mirror(&mut self, mirror: Option<u32>) {
        IdPass::set_skip_mirror(self, mirror)
    }

    fn render_batch(&mut self, frusta: &[OffAxisFrustum]) -> Result<Vec<Vec<u32>>> {
        IdPass::render_batch(self, frusta)
    }
}

/// The ID source for `choice`; `ctx` is used (and required) only where the GPU is chosen.
pub fn make_source<'w>(
    choice: SourceChoice,
    world: &'w World,
    layout: MirrorLayout,
    ctx: impl FnOnce() -> Result<GpuContext>,
) -> Result<Box<dyn IdSource + 'w>> {
    Ok(match choice {
        SourceChoice::Ray => Box::new(RayIdSource::new(world, layout)),
        SourceChoice::Gpu => Box::new(IdPass::new(ctx()?, world, &layout)?),
        SourceChoice::Auto => {
            let ctx = ctx()?;
            if ctx.report.is_cpu() {
                Box::new(RayIdSource::new(world, layout))
            } else {
                Box::new(IdPass::new(ctx, world, &layout)?)
            }
        }
    })
}
