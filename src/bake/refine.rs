//! Sub-texel refinement of ID images (docs/METHOD.md §8): one sample per texel centre never
//! sees a triangle that falls between centres, however many eye points are taken — the holes
//! of dense meshes. Where a texel's id differs from a 4-neighbour's, an edge crosses the pair,
//! and that is where such triangles are (thin parts, silhouettes, a mesh's own triangles): those
//! texels get `k × k` extra rays, traced with the tracer's BVH for either ID source, so both
//! sources compute the same refined sets. Uniform regions cost nothing.

use glam::Vec2;
use rayon::prelude::*;

use super::source::ray_id;
use crate::geometry::{OffAxisFrustum, Ray};
use crate::pvs::MirrorLayout;
use crate::world::World;

/// One id found by a refinement ray: the texel it lies in and the ray (the incident beam of a
/// mirror cell is computed from it).
#[derive(Clone, Copy, Debug)]
pub struct SubSample {
    pub pixel: u32,
    pub id: u32,
    pub ray: Ray,
}

/// Texels of `img` (row-major, `width × height`) whose id differs from one of their
/// 4-neighbours', among those `mask` marks (`None`: all).
pub fn discontinuity_texels(img: &[u32], width: u32, height: u32, mask: Option<&[bool]>) -> Vec<u32> {
    let (w, h) = (width as usize, height as usize);
    (0..w * h)
        .filter(|&p| mask.is_none_or(|m| m[p]))
        .filter(|&p| {
            let (x, y, id) = (p % w, p / w, img[p]);
            (x > 0 && img[p - 1] != id)
                || (x + 1 < w && img[p + 1] != id)
                || (y > 0 && img[p - w] != id)
                || (y + 1 < h && img[p + w] != id)
        })
        .map(|p| p as u32)
        .collect()
}

/// The ids the `k × k` sub-texel rays of every discontinuity texel of `img` see that differ
/// from the texel's own id, each texel's distinct ids once. `skip` is the mirror left out (map
/// G), as for the image itself; texels outside `mask` (`None`: none) are not refined. `k` ≤ 1
/// refines nothing.
pub fn refine(
    world: &World,
    layout: &MirrorLayout,
    skip: u32,
    frustum: &OffAxisFrustum,
    img: &[u32],
    mask: Option<&[bool]>,
    k: u32,
) -> Vec<SubSample> {
    if k <= 1 {
        return Vec::new();
    }
    discontinuity_texels(img, frustum.width, frustum.height, mask)
        .into_par_iter()
        .flat_map_iter(|p| {
            let (x, y) = (p % frustum.width, p / frustum.width);
            let mut found: Vec<SubSample> = Vec::new();
            for j in 0..k {
                for i in 0..k {
                    let at = Vec2::new(x as f32 + (i as f32 + 0.5) / k as f32, y as f32 + (j as f32 + 0.5) / k as f32);
                    let ray = frustum.ray_at(at);
                    let id = ray_id(world, layout, skip, &ray, frustum.near_t(&ray));
                    if id != 0 && id != img[p as usize] && !found.iter().any(|s| s.id == id) {
                        found.push(SubSample { pixel: p, id, ray });
                    }
                }
            }
            found
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discontinuities_are_the_texels_beside_an_id_change() {
        // 4 × 3: a vertical edge between columns 1 and 2 in rows 0 and 1, a horizontal one
        // between rows 1 and 2 in columns 2 and 3.
        #[rustfmt::skip]
        let img = [
            1, 1, 2, 2,
            1, 1, 2, 2,
            1, 1, 1, 1,
        ];
        assert_eq!(discontinuity_texels(&img, 4, 3, None), vec![1, 2, 5, 6, 7, 10, 11]);
        let left_half: Vec<bool> = (0..12).map(|p| p % 4 < 2).collect();
        assert_eq!(discontinuity_texels(&img, 4, 3, Some(&left_half)), vec![1, 5]);
        assert!(discontinuity_texels(&[7; 12], 4, 3, None).is_empty());
        assert!(discontinuity_texels(&[], 0, 0, None).is_empty());
    }
}
