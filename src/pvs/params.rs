//! Bake parameters and the presets (`paper` = the paper's densities).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The largest densities the bake accepts (the manifest's `[bake]` is held to the same).
pub const MAX_CELLS_PER_AXIS: u32 = 1024;
pub const MAX_FACE_GRID: u32 = 256;
pub const MAX_MIRROR_GRID: u32 = 256;
pub const MAX_PATCH_GRID: u32 = 64;
pub const MAX_FACE_RES: u32 = 4096;
/// Eye points per cell or back patch: far beyond any convergence seen (the dense preset's
/// maximum is 256), and small enough that a bake always ends.
pub const MAX_SAMPLES: u32 = 65_536;

/// What one stored set costs at least in memory: the bitmap's header and one container.
const BYTES_PER_SET: u64 = 64;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BakeParams {
    pub cells: [u32; 3],
    /// Face patches per view-box face side (g).
    pub face_grid: u32,
    /// ID-buffer resolution per face side (g·s).
    pub face_res: u32,
    pub min_samples: u32,
    pub max_samples: u32,
    /// A face stops being sampled once its last `stop_after` eye points together added at most
    /// `stop_growth` × its entries (0: added nothing, the strict rule).
    pub stop_after: u32,
    /// The relative growth below which a face counts as converged. The strict rule (0) never
    /// holds where sub-pixel polygons flicker in and out of the ID buffer (paper-hall: every
    /// cell ran to the maximum), so the presets allow a small growth.
    #[serde(default)]
    pub stop_growth: f32,
    /// View box = cell scaled by this (docs/METHOD.md §2, k ≥ 1).
    pub box_scale: f32,
    /// Mirror cells per mirror side (n_q) and half-box patches per face side (n_p).
    pub mirror_grid: u32,
    pub patch_grid: u32,
    pub seed: u64,
    /// PVS granularity: at most this many consecutive polygons of one object, spatially compact,
    /// form a cluster, and a set that holds any polygon of a cluster holds all of it (0: single
    /// polygons, the paper's granularity). Trades a measured overestimation for the misses of
    /// meshes whose triangles are smaller than a texel (docs/METHOD.md §8).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub cluster_polygons: u32,
    /// Sub-texel refinement: every texel whose id differs from a neighbour's gets this many
    /// extra rays per side, and what they see joins its patch's set (0: off, the paper's one
    /// sample per texel; 1 is refused, its one ray would be the texel centre again;
    /// docs/METHOD.md §8).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub refine_rays: u32,
    /// Texel jitter: each eye point samples its ID texels at its own point inside each texel (a
    /// seeded low-discrepancy sequence) instead of always at the centre, so that over a cell's
    /// eye points every texel is covered like a supersampled one, for no extra rays (false: the
    /// paper's centres; docs/METHOD.md §8).
    #[serde(default, skip_serializing_if = "is_false")]
    pub jitter: bool,
    /// Convergence judged per face patch instead of per face: a converged patch is no longer
    /// sampled (the ray source traces none of its texels). Faster, and measured to miss more
    /// (benches/README.md, "Sampling where it pays"), so off in every preset.
    #[serde(default, skip_serializing_if = "is_false")]
    pub patch_convergence: bool,
    /// Global sampling: every bake ray's hit also joins the sets of every other view cell the
    /// ray crosses before it (docs/METHOD.md §8, `bake::global`).
    #[serde(default, skip_serializing_if = "is_false")]
    pub global_sampling: bool,
    /// Line sampling: this many rays per face patch (F) and per back patch and mirror cell (G)
    /// from random points of the cell (back patch), and mutations around what they find new
    /// (0: off; docs/METHOD.md §8, `bake::lines`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub line_rays: u32,
    /// Patch-border dilation: an id seen in a texel next to a patch (F) or mirror-cell (G)
    /// border also joins the neighbouring set across it; lines that close are seen from
    /// nearby origins through the other set (docs/METHOD.md §8).
    #[serde(default, skip_serializing_if = "is_false")]
    pub dilate: bool,
    /// Eye points per back patch of map G at most, when it differs from `max_samples` (0: the
    /// same): G's renders are cheap and its tiny-triangle misses need more of them.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub mirror_samples: u32,
    /// Eye points of the whole F bake, shared by its cells: each cell takes at most
    /// `eye_budget / cells`, within `min_samples..=max_samples` (0: `max_samples` each). Global
    /// and line samples spread every cell's rays over the others, so a grid of many cells needs
    /// fewer eye points per cell than one of a few.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub eye_budget: u32,
    /// Eye points of the whole G bake, shared by the back patches of the mirrors some cell sees:
    /// each back patch takes at most `mirror_budget / patches`, within
    /// `min_samples..=mirror_samples` (0: `mirror_samples` each). As for F, line samples spread
    /// the origins over each back patch, so two mirrors need fewer eye points per back patch
    /// than one.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub mirror_budget: u32,
}

/// The most refinement rays per texel side: 8 × 8 = 64 rays per discontinuity texel.
pub const MAX_REFINE_RAYS: u32 = 8;

/// Polygons per cluster of the accurate preset: with clusters alone (no neighbourhoods, commit
/// 15e2ce8: `bake --preset paper --cluster 16|64`, `verify --views 8 --seed 7`) 16 and 64 gave
/// paper-hall the same PVS pixel error (2.6e-5), and 16 drew fewer polygons.
pub const ACCURATE_CLUSTER: u32 = 16;

/// Refinement rays per texel side of the accurate preset. Measured with the ray source
/// (`bake --source ray [--refine 2]`, `verify --views 8|4 --seed 7`, 320×240, 2026-12-17), clusters
/// of 16 on in both: on the kitchen (1M triangles) the PVS pixel error 2.9e-3 → 7.4e-4 (worst view
/// 1.1e-2 → 4.7e-3), F / G set miss 1.3e-3 / 3.7e-3 → 3.0e-4 / 7.0e-4, for 1.6× the bake and
/// 44 % more polygons drawn (benches/README.md, "Sub-texel refinement"); on paper-hall F / G miss 2.7e-3 / 1.3e-4 → 2.4e-3 / 1.0e-4 for
/// 1.9× the bake. Dense real content is what the default is for.
pub const ACCURATE_REFINE: u32 = 2;

/// Line-sample rays per face patch (and per back patch and mirror cell) of the accurate preset.
pub const ACCURATE_LINE_RAYS: u32 = 256;

/// Eye points of the accurate preset's whole F bake: 8 per cell on a grid of 100 cells (line and
/// global samples spread the origins instead), up to 64 on grids of at most 12.
pub const ACCURATE_EYE_BUDGET: u32 = 800;

/// Eye points per back patch of map G at most in the accurate preset.
pub const ACCURATE_MIRROR_SAMPLES: u32 = 16;

/// Eye points of the accurate preset's whole G bake: 16 per back patch for one mirror at the
/// default 5 × 5 patches per face (125 back patches), 8 for two. Measured with the ray source
/// (`bake --mirror-samples 8|16` or `--mirror-budget 0`, `verify --seed 7`): mirror-45 (one
/// mirror) needs 16 (G set miss 2.5e-3 at 8, 7.3e-4 at 16); on paper-hall the 8 eye points
/// beyond the first 8 changed neither its G miss (5.7e-5) nor its pixel error, and its map G
/// takes 9.6–11.7 s instead of 17.5 s; two-mirrors and veach-ajar stay at 7.1e-5 and 8.5e-6
/// with 8 (benches/README.md, "A G eye-point budget").
pub const ACCURATE_MIRROR_BUDGET: u32 = 2000;

/// The most line-sample rays per set.
pub const MAX_LINE_RAYS: u32 = 65_536;

pub(crate) fn is_zero(v: &u32) -> bool {
    *v == 0
}

fn is_false(v: &bool) -> bool {
    !*v
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The default: the paper's densities, each looked-up set widened to the clusters (of 16
    /// polygons) touching its own, 2 × 2 sub-texel rays wherever an ID image changes id, texel
    /// jitter and global sampling (benches/README.md, "Accurate PVS"; [`ACCURATE_CLUSTER`],
    /// [`ACCURATE_REFINE`], [`BakeParams::jitter`], [`BakeParams::global_sampling`]).
    Accurate,
    /// The paper's densities: the manifest's cells (10 × 10), 10 × 10 patches, 8 px per patch.
    Paper,
    /// Quick look: 4 px per patch, few samples.
    Fast,
    /// 16 px per patch, many samples.
    Dense,
}

crate::util::named_enum!(Preset { Accurate => "accurate", Paper => "paper", Fast => "fast", Dense => "dense" });

impl Preset {
    /// What `bake` and `demo` use when no `--preset` is given: the accurate one.
    pub const fn default_for_cli() -> Preset {
        Preset::Accurate
    }
}

impl BakeParams {
    /// Feeds every parameter to `h` field by field (bit patterns, fixed order): a cache key
    /// that does not change with a serializer's formatting or a `Debug` impl.
    pub fn hash_into(&self, h: &mut crate::util::ContentHasher) {
        let BakeParams {
            cells,
            face_grid,
            face_res,
            min_samples,
            max_samples,
            stop_after,
            stop_growth,
            box_scale,
            mirror_grid,
            patch_grid,
            seed,
            cluster_polygons,
            refine_rays,
            jitter,
            patch_convergence,
            global_sampling,
            line_rays,
            dilate,
            mirror_samples,
            eye_budget,
            mirror_budget,
        } = *self;
        h.u32s(&cells).u32s(&[face_grid, face_res, min_samples, max_samples, stop_after, mirror_grid, patch_grid]);
        h.f32s(&[stop_growth, box_scale]).u32s(&[seed as u32, (seed >> 32) as u32, cluster_polygons]);
        // Only when on, so that every key of a bake without refinement stays what it was.
        if refine_rays != 0 {
            h.u32s(&[refine_rays]);
        }
        if jitter {
            h.u32s(&[0x6a69_7474]);
        }
        if patch_convergence {
            h.u32s(&[0x7061_7463]);
        }
        if global_sampling {
            h.u32s(&[0x676c_6f62]);
        }
        if line_rays != 0 {
            h.u32s(&[0x6c69_6e65, line_rays]);
        }
        if dilate {
            h.u32s(&[0x6469_6c61]);
        }
        if mirror_samples != 0 {
            h.u32s(&[0x6d73_6d70, mirror_samples]);
        }
        if eye_budget != 0 {
            h.u32s(&[0x6579_6562, eye_budget]);
        }
        if mirror_budget != 0 {
            h.u32s(&[0x6d69_6264, mirror_budget]);
        }
    }

    pub fn preset(preset: Preset, cells: [u32; 3], face_grid: u32, mirror_grid: u32, patch_grid: u32) -> BakeParams {
        let (px, min, max, k, growth) = match preset {
            Preset::Accurate | Preset::Paper => (8, 8, 64, 4, 0.002),
            Preset::Fast => (4, 4, 16, 2, 0.01),
            Preset::Dense => (16, 16, 256, 8, 0.0005),
        };
        BakeParams {
            cells,
            face_grid,
            // Saturating: an absurd face grid is refused by `validate`, not an overflow here.
            face_res: face_grid.saturating_mul(px),
            min_samples: min,
            max_samples: max,
            stop_after: k,
            stop_growth: growth,
            box_scale: 3.0,
            mirror_grid,
            patch_grid,
            seed: 1,
            cluster_polygons: if preset == Preset::Accurate { ACCURATE_CLUSTER } else { 0 },
            refine_rays: if preset == Preset::Accurate { ACCURATE_REFINE } else { 0 },
            jitter: preset == Preset::Accurate,
            patch_convergence: false,
            global_sampling: preset == Preset::Accurate,
            line_rays: if preset == Preset::Accurate { ACCURATE_LINE_RAYS } else { 0 },
            dilate: preset == Preset::Accurate,
            mirror_samples: if preset == Preset::Accurate { ACCURATE_MIRROR_SAMPLES } else { 0 },
            eye_budget: if preset == Preset::Accurate { ACCURATE_EYE_BUDGET } else { 0 },
            mirror_budget: if preset == Preset::Accurate { ACCURATE_MIRROR_BUDGET } else { 0 },
        }
    }

    /// The preset at the densities the scene's manifest asks for (`[bake]`).
    pub fn for_scene(preset: Preset, scene: &crate::scene::Scene) -> BakeParams {
        let b = &scene.bake;
        BakeParams::preset(preset, b.cells, b.face_grid, b.mirror_grid, b.patch_grid)
    }

    /// Checks every parameter; the error names the first bad field (its library name: the
    /// CLI prints the flag that sets it).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, message: String| Err(Error::Param { field, message });
        if let Some(&c) = self.cells.iter().find(|&&c| c == 0 || c > MAX_CELLS_PER_AXIS) {
            return bad("cells", format!("{c} cells along an axis: must be in 1..={MAX_CELLS_PER_AXIS}"));
        }
        for (field, v, max) in [
            ("face_grid", self.face_grid, MAX_FACE_GRID),
            ("mirror_grid", self.mirror_grid, MAX_MIRROR_GRID),
            ("patch_grid", self.patch_grid, MAX_PATCH_GRID),
        ] {
            if v == 0 || v > max {
                return bad(field, format!("{v} must be in 1..={max}"));
            }
        }
        if self.face_res == 0 || self.face_res % self.face_grid != 0 || self.face_res > MAX_FACE_RES {
            return bad(
                "face_res",
                format!(
                    "{} must be a multiple of the face grid {} (at most {MAX_FACE_RES})",
                    self.face_res, self.face_grid
                ),
            );
        }
        if self.max_samples > MAX_SAMPLES {
            return bad("max_samples", format!("{} must be at most {MAX_SAMPLES}", self.max_samples));
        }
        if self.min_samples == 0 || self.min_samples > self.max_samples {
            return bad(
                "min_samples",
                format!("{} must be in 1..=max_samples ({})", self.min_samples, self.max_samples),
            );
        }
        // K = 0 would judge convergence over no eye points at all.
        if self.stop_after == 0 || self.stop_after > MAX_SAMPLES {
            return bad("stop_after", format!("{} must be in 1..={MAX_SAMPLES}", self.stop_after));
        }
        if !(self.stop_growth >= 0.0 && self.stop_growth < 1.0) {
            return bad("stop_growth", format!("{} must be in [0, 1)", self.stop_growth));
        }
        if self.cluster_polygons > 4096 {
            return bad("cluster_polygons", format!("{} must be at most 4096 (0: off)", self.cluster_polygons));
        }
        if self.refine_rays == 1 || self.refine_rays > MAX_REFINE_RAYS {
            return bad("refine_rays", format!("{} must be 0 (off) or in 2..={MAX_REFINE_RAYS}", self.refine_rays));
        }
        if self.mirror_samples > MAX_SAMPLES || (self.mirror_samples != 0 && self.mirror_samples < self.min_samples) {
            return bad(
                "mirror_samples",
                format!(
                    "{} must be 0 (as max_samples) or in min_samples ({})..={MAX_SAMPLES}",
                    self.mirror_samples, self.min_samples
                ),
            );
        }
        if self.line_rays > MAX_LINE_RAYS {
            return bad("line_rays", format!("{} must be at most {MAX_LINE_RAYS} (0: off)", self.line_rays));
        }
        if !(self.box_scale >= 1.0 && self.box_scale.is_finite()) {
            return bad("box_scale", format!("{} must be a finite number of at least 1", self.box_scale));
        }
        Ok(())
    }

    /// [`validate`](Self::validate), then the memory the bake's sets will take for a scene
    /// with `mirrors` mirrors, against [`crate::budget`]: map F with its beams (cells × face
    /// patches × 2) and map G (mirrors × half-box patches × mirror cells), refused before any
    /// work. The estimate counts one small container per set, a lower bound.
    pub fn validate_budget(&self, mirrors: usize) -> Result<()> {
        self.validate()?;
        let cells = self.cells.iter().map(|&c| c as u64).product::<u64>();
        let f_sets = crate::budget::times(cells, 2 * self.patches_per_cell() as u64);
        crate::budget::check(
            "cells",
            format!("map F of {cells} cells × {} face patches (with beams)", self.patches_per_cell()),
            crate::budget::times(f_sets, BYTES_PER_SET),
        )?;
        let per_mirror = 5 * (self.patch_grid as u64).pow(2) * (self.mirror_grid as u64).pow(2);
        crate::budget::check(
            "mirror_grid",
            format!(
                "map G of {mirrors} mirrors × {} half-box patches × {} mirror cells (mirror_grid {}, patch_grid {})",
                5 * (self.patch_grid as u64).pow(2),
                (self.mirror_grid as u64).pow(2),
                self.mirror_grid,
                self.patch_grid
            ),
            crate::budget::times(crate::budget::times(per_mirror, mirrors as u64), BYTES_PER_SET),
        )
    }

    /// Eye points per view cell at most, for a grid of `cells` cells ([`BakeParams::eye_budget`]).
    pub fn cell_max_samples(&self, cells: usize) -> u32 {
        self.budget_share(self.eye_budget, cells, self.max_samples)
    }

    /// Eye points per back patch of map G at most when `back_patches` back patches are baked
    /// ([`BakeParams::mirror_budget`]); never more than [`BakeParams::mirror_max_samples`].
    pub fn back_patch_max_samples(&self, back_patches: usize) -> u32 {
        self.budget_share(self.mirror_budget, back_patches, self.mirror_max_samples())
    }

    /// `budget` shared by `parts`, within `min_samples..=max` (no budget: `max` each).
    fn budget_share(&self, budget: u32, parts: usize, max: u32) -> u32 {
        if budget == 0 {
            return max;
        }
        let share = (budget as usize / parts.max(1)).min(u32::MAX as usize) as u32;
        share.clamp(self.min_samples.min(max), max)
    }

    /// Eye points per back patch of map G at most, whatever the budget.
    pub fn mirror_max_samples(&self) -> u32 {
        if self.mirror_samples == 0 {
            self.max_samples
        } else {
            self.mirror_samples
        }
    }

    pub fn patches_per_cell(&self) -> usize {
        6 * (self.face_grid * self.face_grid) as usize
    }
}

/// The ID source a bake used, as its report and cache key name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceName {
    Gpu,
    Ray,
}

crate::util::named_enum!(SourceName { Gpu => "gpu", Ray => "ray" });

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eye_budget_is_shared_by_the_cells_within_the_sample_bounds() {
        let p = BakeParams::preset(Preset::Accurate, [10, 1, 10], 10, 10, 5);
        assert_eq!((p.min_samples, p.max_samples, p.eye_budget), (8, 64, ACCURATE_EYE_BUDGET));
        assert_eq!(p.cell_max_samples(100), 8);
        assert_eq!(p.cell_max_samples(4), 64, "a few cells each take the maximum");
        assert_eq!(p.cell_max_samples(20), 40);
        assert_eq!(p.cell_max_samples(10_000), 8, "never below the minimum");
        assert_eq!(BakeParams { eye_budget: 0, ..p }.cell_max_samples(100), 64, "no budget: the maximum");
        assert_eq!(p.mirror_max_samples(), ACCURATE_MIRROR_SAMPLES);
        assert_eq!(BakeParams { mirror_samples: 0, ..p }.mirror_max_samples(), 64);
    }

    #[test]
    fn validate_refuses_each_bound_and_names_the_field() {
        let p = BakeParams::preset(Preset::Accurate, [10, 1, 10], 10, 10, 5);
        assert!(p.validate().is_ok());
        let refused = |q: BakeParams, field: &str| {
            let e = q.validate().expect_err(field).to_string();
            assert!(e.contains(field), "{e}");
        };
        refused(BakeParams { min_samples: 0, ..p }, "min_samples");
        refused(BakeParams { min_samples: p.max_samples + 1, ..p }, "min_samples");
        refused(BakeParams { stop_after: 0, ..p }, "stop_after");
        refused(BakeParams { cluster_polygons: 5000, ..p }, "cluster_polygons");
        refused(BakeParams { refine_rays: 1, ..p }, "refine_rays");
        refused(BakeParams { mirror_samples: p.min_samples - 1, ..p }, "mirror_samples");
        refused(BakeParams { mirror_samples: MAX_SAMPLES + 1, ..p }, "mirror_samples");
        assert!(BakeParams { mirror_samples: p.min_samples, ..p }.validate().is_ok(), "the minimum itself is allowed");
        assert!(BakeParams { cluster_polygons: 4096, ..p }.validate().is_ok());
    }

    #[test]
    fn every_parameter_survives_the_report_and_keys_the_cache() {
        let p = BakeParams::preset(Preset::Accurate, [10, 1, 10], 10, 10, 5);
        // The options written only when set still come back (a report or header read again).
        let json = serde_json::to_string(&p).unwrap();
        assert!(json.contains("\"line_rays\":256") && json.contains("\"mirror_budget\":2000"), "{json}");
        let back: BakeParams = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p);
        let hash = |q: &BakeParams| {
            let mut h = crate::util::ContentHasher::default();
            q.hash_into(&mut h);
            h.finish_hex()
        };
        assert_ne!(hash(&p), hash(&BakeParams { seed: p.seed | 1 << 40, ..p }), "the seed's high bits count");
        assert_ne!(hash(&p), hash(&BakeParams { mirror_budget: 1000, ..p }));
        assert_eq!(hash(&p), hash(&back));
    }

    #[test]
    fn the_mirror_budget_is_shared_by_the_back_patches_within_the_sample_bounds() {
        let p = BakeParams::preset(Preset::Accurate, [10, 1, 10], 10, 10, 5);
        assert_eq!((p.mirror_samples, p.mirror_budget), (ACCURATE_MIRROR_SAMPLES, ACCURATE_MIRROR_BUDGET));
        assert_eq!(p.back_patch_max_samples(125), 16, "one mirror's half box: the maximum");
        assert_eq!(p.back_patch_max_samples(250), 8);
        assert_eq!(p.back_patch_max_samples(160), 12);
        assert_eq!(p.back_patch_max_samples(10_000), 8, "never below the minimum");
        assert_eq!(p.back_patch_max_samples(1), 16, "never above mirror_samples");
        assert_eq!(BakeParams { mirror_budget: 0, ..p }.back_patch_max_samples(250), 16, "no budget");
        let paper = BakeParams::preset(Preset::Paper, [10, 1, 10], 10, 10, 5);
        assert_eq!(paper.back_patch_max_samples(250), paper.max_samples, "the paper preset has none");
    }
}
