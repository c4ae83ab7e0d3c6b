//! Judging occlusion-culled frames (issue 23): against the same camera's frame without
//! occlusion culling, every differing pixel is either a false cull — the frame without it shows a
//! polygon none of whose triangles the occlusion test drew — or a tie: the polygon was drawn, and
//! a coplanar polygon drawn in another order won the depth test. False culls are the `occlusion`
//! class, `occlusion_error` in `verify`'s summary; by construction there are none.

use serde::Serialize;

use crate::error::Result;
use crate::gpu::Renderer;
use crate::ids::PolygonId;
use crate::tracer::Frame;
use crate::world::World;

/// Where an occlusion frame differs from the frame without occlusion culling.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct OcclusionJudgement {
    /// Share of pixels showing, without occlusion culling, a polygon the test dropped (none of
    /// its triangles drawn; judged at the first layer that differs).
    pub false_cull_rate: f64,
    /// Share of pixels that differ where the polygon was drawn (coplanar ties).
    pub tie_rate: f64,
    /// The first false cull: (layer, pixel, polygon), for the report.
    pub first_false_cull: Option<(usize, usize, u32)>,
}

/// Judges `occluded`, the frame `renderer` drew last (with occlusion culling), against
/// `reference`, the same camera drawn without it.
pub fn judge_occlusion(
    world: &World,
    renderer: &Renderer,
    reference: &Frame,
    occluded: &Frame,
) -> Result<OcclusionJudgement> {
    let scene = &world.scene;
    let drawn = renderer.occlusion_drawn()?;
    let pixels = reference.ids.first().map_or(0, |l| l.len());
    let (mut false_culls, mut ties) = (0usize, 0usize);
    let mut first = None;
    let at = |f: &Frame, k: usize, i: usize| f.ids.get(k).map_or(0, |l| l[i]);
    let layers = reference.ids.len().max(occluded.ids.len());
    for px in 0..pixels {
        let Some(layer) = (0..layers).find(|&k| at(reference, k, px) != at(occluded, k, px)) else { continue };
        let shown = at(reference, layer, px);
        // The mirror the layer is seen through (the layer below's polygon); the direct view's
        // mirrors are drawn without the test (they mark the stencil).
        let below = if layer == 0 { 0 } else { at(reference, layer - 1, px) };
        // (A faulty frame can show a reflection where the layer below shows nothing.)
        let mirror = if below == 0 { None } else { scene.mirror_of(PolygonId(below)) };
        let untested = shown != 0 && layer == 0 && scene.mirror_of(PolygonId(shown)).is_some();
        let was_drawn = shown != 0 && (untested || drawn.get(layer).is_some_and(|set| set.contains(&(mirror, shown))));
        if was_drawn {
            ties += 1;
        } else {
            false_culls += 1;
            first.get_or_insert((layer, px, shown));
        }
    }
    let n = pixels.max(1) as f64;
    Ok(OcclusionJudgement {
        false_cull_rate: false_culls as f64 / n,
        tie_rate: ties as f64 / n,
        first_false_cull: first,
    })
}
