//! The baked sets themselves, as the database stores them and the walkthrough reads them: per
//! view cell and face patch the polygons and mirror cells seen (map F) with the incident beams,
//! per mirror and back half-box patch and mirror cell the reflected PVS (map G).

use roaring::RoaringBitmap;

use super::mirrors::MirrorLayout;
use super::params::BakeParams;

/// The baked sets of one view cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellPvs {
    /// Eye points rendered.
    pub samples: u32,
    /// Face renders made (converged faces are no longer rendered).
    pub renders: u32,
    /// `patches[face * g² + j * g + i]`: patch (i, j) of the face image (j = image row):
    /// polygon ids and mirror-cell ids seen through it.
    pub patches: Vec<RoaringBitmap>,
    /// Per patch, the incident beams its pixels see: [`MirrorLayout::beam_code`]s of
    /// (mirror cell, front half-box patch). Empty for scenes without mirrors.
    pub beams: Vec<RoaringBitmap>,
}

impl CellPvs {
    /// A cell that was not sampled (unwalkable): zero samples, empty sets.
    pub fn skipped(params: &BakeParams, with_beams: bool) -> CellPvs {
        let n = params.patches_per_cell();
        CellPvs {
            samples: 0,
            renders: 0,
            patches: vec![RoaringBitmap::new(); n],
            beams: vec![RoaringBitmap::new(); if with_beams { n } else { 0 }],
        }
    }

    /// Was this cell sampled? (Skipped cells have no samples.)
    pub fn is_baked(&self) -> bool {
        self.samples > 0
    }

    pub fn union(&self) -> RoaringBitmap {
        self.patches.iter().fold(RoaringBitmap::new(), |a, b| a | b)
    }

    /// Records `id`, seen along `ray` (built only for a mirror cell), into face patch `patch`'s
    /// set, and a mirror cell's [`incident_beam`] beside it: how every bake sample of F is
    /// recorded. Returns the new entries.
    pub fn record(
        &mut self,
        scene: &crate::scene::Scene,
        layout: &MirrorLayout,
        patch: usize,
        id: u32,
        ray: impl FnOnce() -> crate::geometry::Ray,
    ) -> u32 {
        let mut added = self.patches[patch].insert(id) as u32;
        if layout.decode(id).is_some() {
            let ray = ray();
            if let Some(code) = incident_beam(scene, layout, id, &ray, ray.origin) {
                added += self.beams[patch].insert(code) as u32;
            }
        }
        added
    }
}

/// The incident beam (docs/METHOD.md §4) that mirror-cell id `id`, seen along `ray`, adds: the
/// beam code of the cell and of the front patch through which the line from the ray's hit on
/// the mirror plane back through `towards` leaves the half-box. `towards` is a point of the ray
/// before the mirror: its origin, or for a global sample the point in the cell that records it
/// (the same line: the same patch but for rounding at a patch border). None for a polygon id, or
/// where that line does not reach the front side. The one beam rule of every F sample.
pub fn incident_beam(
    scene: &crate::scene::Scene,
    layout: &MirrorLayout,
    id: u32,
    ray: &crate::geometry::Ray,
    towards: glam::Vec3,
) -> Option<u32> {
    let c = layout.decode(id)?;
    let mirror = &scene.mirrors[c.mirror as usize];
    let t = mirror.plane.intersect_ray(ray.origin, ray.dir)?;
    let front = layout.exit_patch(mirror, ray.origin + ray.dir * t, towards)?;
    Some(layout.beam_code(c, front))
}

/// G of one mirror.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorPvs {
    /// False for a mirror no view cell sees (nothing computed, nothing stored).
    pub baked: bool,
    /// Eye points rendered per back patch.
    pub samples: Vec<u32>,
    /// `sets[p * n_q² + j * n_q + i]` = F_m[(i, j), p].
    pub sets: Vec<RoaringBitmap>,
}

impl MirrorPvs {
    pub fn unbaked() -> Self {
        MirrorPvs { baked: false, samples: Vec::new(), sets: Vec::new() }
    }

    pub fn set(&self, layout: &MirrorLayout, patch: u32, i: u32, j: u32) -> &RoaringBitmap {
        &self.sets[layout.g_set_index(patch, i, j)]
    }
}

#[cfg(test)]
mod tests {
    use glam::{DVec3, Vec3};

    use super::*;
    use crate::geometry::Ray;
    use crate::scene::Mirror;
    use crate::util::Rng;

    use crate::scene::bundled as scene;

    /// Within this share of a patch or mirror-cell side from its border, rounding may pick the
    /// neighbour: such rays are not judged.
    const TOL: f64 = 1e-4;

    /// The front patch (docs/METHOD.md §3–§4) through which the line from `x` (on the mirror)
    /// through `eye` leaves the front half-box, found without `MirrorLayout::exit_patch`: front
    /// patch p is the mirror image of back patch p, so it is the one reflected back-patch
    /// rectangle the line crosses beyond `x`. None near a border.
    fn front_patch(layout: &MirrorLayout, mirror: &Mirror, x: DVec3, eye: DVec3) -> Option<u32> {
        let d = eye - x;
        let (mut inside, mut touched) = (None, 0);
        for p in 0..layout.patches_per_half_box() {
            let back = layout.back_patch_rect(mirror, p);
            let o = mirror.plane.reflect_point(back.origin).as_dvec3();
            let (u, v) = (mirror.plane.reflect_dir(back.u).as_dvec3(), mirror.plane.reflect_dir(back.v).as_dvec3());
            let n = u.cross(v);
            let s = (o - x).dot(n) / d.dot(n);
            if !(s.is_finite() && s > 0.0) {
                continue;
            }
            let q = x + d * s - o;
            let (a, b) = (q.dot(u) / u.length_squared(), q.dot(v) / v.length_squared());
            let within = |c: f64, tol: f64| (-tol..=1.0 + tol).contains(&c);
            if within(a, TOL) && within(b, TOL) {
                touched += 1;
                if within(a, -TOL) && within(b, -TOL) {
                    inside = Some(p);
                }
            }
        }
        inside.filter(|_| touched == 1)
    }

    /// The front half-box the reflected back patches tile is the one METHOD.md §3 defines: the
    /// mirror rectangle grown by 0.25 × its longer side on every side, 1.0 × it deep.
    fn assert_half_box(layout: &MirrorLayout, mirror: &Mirror) {
        let r = &mirror.rect;
        let (w, h) = (r.u.length() as f64, r.v.length() as f64);
        let side = w.max(h);
        let (u, v, n) = (r.u.as_dvec3() / w, r.v.as_dvec3() / h, mirror.plane.normal.as_dvec3());
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in 0..layout.patches_per_half_box() {
            let b = layout.back_patch_rect(mirror, p);
            for c in b.corners() {
                let q = mirror.plane.reflect_point(c).as_dvec3() - r.origin.as_dvec3();
                let local = DVec3::new(q.dot(u), q.dot(v), q.dot(n));
                (lo, hi) = (lo.min(local), hi.max(local));
            }
        }
        let m = 0.25 * side;
        let want = (DVec3::new(-m, -m, 0.0), DVec3::new(w + m, h + m, side));
        assert!((lo - want.0).abs().max_element() < 1e-4 && (hi - want.1).abs().max_element() < 1e-4, "{lo} {hi}");
    }

    /// `record` against a computation by hand: the mirror-cell id along a ray adds the id and
    /// exactly the beam (cell, front patch of the line from the ray's hit on the mirror plane
    /// back through its origin), each counted once when new; a polygon id adds no beam and never
    /// builds the ray. Eyes from 2 % of the mirror's side (inside the half-box: METHOD.md §4's
    /// Fig. 3 case, and closer than one ray unit) to 2.5 sides away.
    #[test]
    fn record_adds_the_id_and_the_beam_of_the_ray_by_hand() {
        for name in ["mirror-45", "two-mirrors"] {
            let s = scene(name);
            let (nq, np) = (4u32, 3u32);
            let layout = MirrorLayout::new(&s, nq, np);
            let mut rng = Rng::new(17);
            let (mut judged, mut skipped) = (0, 0);
            // Records that added (id, beam): (new, new), (old, new), (old, old).
            let mut cases = [0u32; 3];
            for (m, mirror) in s.mirrors.iter().enumerate() {
                assert_half_box(&layout, mirror);
                let mut pvs = CellPvs {
                    samples: 1,
                    renders: 1,
                    patches: vec![RoaringBitmap::new(); 3],
                    beams: vec![RoaringBitmap::new(); 3],
                };
                let (n, r) = (mirror.plane.normal, &mirror.rect);
                let side = r.u.length().max(r.v.length());
                for _ in 0..400 {
                    // A point well inside mirror cell (i, j), an eye in front of it.
                    let (i, j) = (rng.below(nq), rng.below(nq));
                    let st = |c: u32, rng: &mut Rng| (c as f32 + 0.1 + 0.8 * rng.next_f32()) / nq as f32;
                    let on = r.point_at(st(i, &mut rng), st(j, &mut rng));
                    let e = Vec3::new(rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0));
                    let e = (e - n * e.dot(n) + n * rng.range_f32(0.1, 1.0)).normalize();
                    let eye = on + e * side * rng.range_f32(0.02, 2.5);
                    let ray = Ray { origin: eye, dir: (on - eye).normalize() };
                    // The hit on the mirror plane and its cell, in f64.
                    let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
                    let nd = n.as_dvec3();
                    let x = o + d * ((mirror.plane.point.as_dvec3() - o).dot(nd) / d.dot(nd));
                    let q = x - r.origin.as_dvec3();
                    let (a, b) = (
                        q.dot(r.u.as_dvec3()) / r.u.as_dvec3().length_squared(),
                        q.dot(r.v.as_dvec3()) / r.v.as_dvec3().length_squared(),
                    );
                    assert_eq!(((a * nq as f64).floor() as u32, (b * nq as f64).floor() as u32), (i, j));
                    let Some(front) = front_patch(&layout, mirror, x, o) else {
                        skipped += 1;
                        continue;
                    };
                    judged += 1;
                    let cell = m as u32 * nq * nq + j * nq + i;
                    let id = s.polygon_count() as u32 + 1 + cell;
                    let code = cell * 5 * np * np + front;
                    let patch = rng.below(3) as usize;
                    let mut want = pvs.clone();
                    let new = (want.patches[patch].insert(id), want.beams[patch].insert(code));
                    let added = pvs.record(&s, &layout, patch, id, || ray);
                    assert_eq!(added, new.0 as u32 + new.1 as u32, "{name}: mirror {m}, eye {eye}");
                    assert_eq!(pvs, want, "{name}: mirror {m}, eye {eye}: cell {i},{j}, front patch {front}");
                    cases[match new {
                        (true, _) => 0,
                        (false, true) => 1,
                        (false, false) => 2,
                    }] += 1;
                    // The same sample again adds nothing.
                    assert_eq!(pvs.record(&s, &layout, patch, id, || ray), 0);
                    assert_eq!(pvs, want);
                }
                // A polygon id (a back-side view of the mirror keeps its polygon's id) adds
                // itself only, and the ray is never built for it.
                for id in [mirror.polygon_ids[0], s.polygon_ids().find(|&p| s.mirror_of(p).is_none()).unwrap()] {
                    let mut want = pvs.clone();
                    let new = want.patches[1].insert(id.0);
                    let no_ray = || -> Ray { panic!("ray built for polygon id {}", id.0) };
                    assert_eq!(pvs.record(&s, &layout, 1, id.0, no_ray), new as u32);
                    assert_eq!(pvs.record(&s, &layout, 1, id.0, no_ray), 0);
                    assert_eq!(pvs, want, "{name}: polygon {}", id.0);
                }
            }
            assert!(skipped * 20 < judged, "{name}: {skipped} rays near a border, {judged} judged");
            assert!(cases.iter().all(|&c| c > 0), "{name}: every kind of record seen: {cases:?}");
        }
    }
}
