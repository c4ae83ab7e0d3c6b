//! Map G (docs/METHOD.md §3): per mirror and back half-box patch p, per mirror cell q, the
//! polygons seen first along the reflected beam B_r(q, p) beyond the mirror plane. Baked like
//! F with the roles swapped: eye points on p, the mirror rectangle as the image plane (near
//! plane just beyond the mirror plane), the mirror itself excluded; pixel block q is cell q.

use glam::{Vec2, Vec3};
use roaring::RoaringBitmap;

use super::source::IdSource;
use crate::error::Result;
use crate::geometry::{OffAxisFrustum, Rect3};
use crate::pvs::mirrors::MirrorLayout;
use crate::pvs::params::BakeParams;
use crate::pvs::MirrorPvs;
use crate::scene::Mirror;
use crate::util::Rng;
use crate::world::World;

/// Stratified points on a back patch: Halton (2, 3) with a seeded shift, as for cells.
fn halton2(k: u32, shift: Vec2) -> Vec2 {
    use super::direct::halton;
    (Vec2::new(halton(k + 1, 2), halton(k + 1, 3)) + shift).fract()
}

/// The eye points of back patch `p` of mirror `m`, in the order map G samples them: a Halton
/// (2, 3) sequence with a seeded shift, kept 0.1 % inside the patch (public so that tests can
/// re-render what the bake rendered, as [`super::EyePoints`] for cells).
pub struct BackPatchEyes {
    rect: Rect3,
    shift: Vec2,
}

impl BackPatchEyes {
    pub fn new(params: &BakeParams, layout: &MirrorLayout, mirror: &Mirror, m: u32, p: u32) -> Self {
        let mut rng = Rng::for_stream(params.seed ^ 0x6d69_7272_6f72, (m as u64) << 32 | p as u64);
        let shift = Vec2::new(rng.next_f32(), rng.next_f32());
        BackPatchEyes { rect: layout.back_patch_rect(mirror, p), shift }
    }

    /// Eye point `k` (from 0).
    pub fn point(&self, k: u32) -> Vec3 {
        let st = halton2(k, self.shift) * 0.998 + 0.001;
        self.rect.point_at(st.x, st.y)
    }
}

/// Map G of mirror `m`, each back patch sampled by at most `max_samples` eye points (the
/// caller shares [`BakeParams::mirror_budget`] out: [`BakeParams::back_patch_max_samples`]).
pub fn bake_mirror(
    source: &mut dyn IdSource,
    world: &World,
    layout: &MirrorLayout,
    m: u32,
    params: &BakeParams,
    max_samples: u32,
) -> Result<MirrorPvs> {
    let scene = &world.scene;
    let mirror = &scene.mirrors[m as usize];
    let nq = layout.mirror_grid;
    let s = (params.face_res / params.face_grid).max(1);
    let res = nq * s;
    let eps = scene.mirror_clip_epsilon();
    let patches = layout.patches_per_half_box();
    let mut out = MirrorPvs {
        baked: true,
        samples: vec![0; patches as usize],
        sets: vec![RoaringBitmap::new(); (patches * layout.cells_per_mirror()) as usize],
    };
    source.set_skip_mirror(Some(m));
    let batch = super::source::RENDERS_PER_CALL as u32;
    for p in 0..patches {
        let eyes = BackPatchEyes::new(params, layout, mirror, m, p);
        let mut conv = super::convergence::Convergence::new(params);
        let mut k = 0;
        while k < max_samples && (k < params.min_samples || !conv.converged()) {
            let n = batch.min(max_samples - k);
            let frusta: Vec<OffAxisFrustum> = (0..n)
                .map(|i| {
                    let eye = eyes.point(k + i);
                    let jitter = super::direct::texel_jitter(params, 1 << 40 | (m as u64) << 32 | p as u64, k + i);
                    let mut f = OffAxisFrustum { eye, rect: mirror.rect, width: res, height: res, near: 0.0, jitter };
                    // Only what lies beyond the mirror plane counts.
                    f.near = f.plane_distance() + eps;
                    f
                })
                .collect();
            for (img, frustum) in source.render_batch(&frusta)?.iter().zip(&frusta) {
                let mut added = 0u32;
                let mut record = |px: u32, id: u32| {
                    let (x, y) = (px % res, px / res);
                    // Row 0 is the rectangle's far (t = 1) edge.
                    let set_of = |x: u32, y: u32| layout.g_set_index(p, x / s, nq - 1 - y / s);
                    added += out.sets[set_of(x, y)].insert(id) as u32;
                    if params.dilate {
                        super::direct::across_block_borders(x, y, s, res, |nx, ny| {
                            added += out.sets[set_of(nx, ny)].insert(id) as u32;
                        });
                    }
                };
                for (px, &id) in img.iter().enumerate().filter(|(_, &id)| id != 0) {
                    record(px as u32, id);
                }
                for sub in super::refine::refine(world, layout, m, frustum, img, None, params.refine_rays) {
                    record(sub.pixel, sub.id);
                }
                conv.record(added);
                k += 1;
                out.samples[p as usize] += 1;
                if k >= params.min_samples && conv.converged() {
                    break;
                }
            }
        }
    }
    source.set_skip_mirror(None);
    // Line samples: origins all over each back patch, not only its eye points.
    super::lines::sample_mirror(world, layout, m, params, &mut out);
    Ok(out)
}
