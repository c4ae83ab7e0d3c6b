//! The paper's Table 1 for a scene's named views: polygons directly visible, visible through
//! mirrors, total drawn and frame time, for the overlay (the paper's, and with occlusion
//! culling), occlusion culling alone (the engine-standard peer), frustum, brute-force and ideal
//! modes side by side (ideal: exactly what the tracer sees, the limit of any culling), with the
//! paper's own figures (docs/METHOD.md §7) for reference.

use serde::Serialize;

use super::frame::{FrameMode, FrameStats, WalkRenderer};
use crate::error::Result;
use crate::scene::model::ViewSpec;
use crate::util::geometric_mean;

/// The paper's Table 1 (SGI Octane, 23,872 quadrilaterals): direct, through mirrors, total,
/// frame seconds — in order of increasing reflection.
pub const PAPER_TABLE1: [(u32, u32, u32, f64); 6] = [
    (2369, 0, 2369, 0.05),
    (5119, 439, 5558, 0.07),
    (4581, 1328, 5909, 0.09),
    (3260, 2888, 6148, 0.11),
    (5292, 3015, 8307, 0.13),
    (7701, 3038, 10739, 0.15),
];

#[derive(Clone, Debug, Serialize)]
pub struct ModeFigures {
    pub polygons_direct: u64,
    pub polygons_reflected: u64,
    pub polygons_drawn: u64,
    pub triangles_submitted: u64,
    /// The median frame's CPU culling + GPU wall time (over the repeats).
    pub frame_seconds: f64,
    pub cpu_cull_seconds: f64,
    /// The median frame's CPU work from the camera to the submitted commands, and its upload.
    pub cpu_seconds: f64,
    pub upload_bytes: u64,
    pub gpu_seconds: Option<f64>,
    pub fallback: Option<crate::walk::visible::Fallback>,
}

impl ModeFigures {
    fn from_stats(s: FrameStats) -> ModeFigures {
        ModeFigures {
            polygons_direct: s.polygons_direct,
            polygons_reflected: s.polygons_reflected,
            polygons_drawn: s.polygons_drawn,
            triangles_submitted: s.triangles_submitted,
            frame_seconds: s.frame_seconds,
            cpu_cull_seconds: s.cpu_cull_seconds,
            cpu_seconds: s.cpu_seconds,
            upload_bytes: s.upload_bytes,
            gpu_seconds: s.gpu_seconds,
            fallback: s.fallback,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Table1Row {
    pub view: String,
    /// The paper's overlay: PVS ∩ frustum.
    pub overlay: ModeFigures,
    /// The overlay with occlusion culling on every pass: PVS ∩ frustum ∩ hierarchical Z.
    pub overlay_occlusion: ModeFigures,
    /// Occlusion culling without a PVS: frustum ∩ hierarchical Z.
    pub occlusion: ModeFigures,
    pub frustum: ModeFigures,
    pub brute: ModeFigures,
    pub ideal: ModeFigures,
    /// The paper's overlay: brute's and frustum's frame times over its own.
    pub speedup_vs_brute: f64,
    pub speedup_vs_frustum: f64,
    /// Frustum culling's frame time over the occlusion-culled overlay's, and over occlusion
    /// culling's alone.
    pub overlay_occlusion_vs_frustum: f64,
    pub occlusion_vs_frustum: f64,
    /// Frustum culling's frame time over ideal's: the most any culling method can gain over
    /// frustum culling in this view on this adapter.
    pub ideal_vs_frustum: f64,
    /// How far each overlay is from the limit: its frame time and polygons drawn over ideal's.
    pub overlay_over_ideal_seconds: f64,
    pub overlay_over_ideal_polygons: f64,
    pub overlay_occlusion_over_ideal_seconds: f64,
    pub overlay_occlusion_over_ideal_polygons: f64,
}

/// `a`'s frame time over `b`'s.
fn time_ratio(a: &ModeFigures, b: &ModeFigures) -> f64 {
    a.frame_seconds / b.frame_seconds.max(1e-12)
}

/// `a`'s polygons drawn over `b`'s.
fn polygon_ratio(a: &ModeFigures, b: &ModeFigures) -> f64 {
    a.polygons_drawn as f64 / b.polygons_drawn.max(1) as f64
}

impl Table1Row {
    /// A view's row from its figures in [`TABLE1_MODES`]' order.
    fn new(
        view: String,
        [overlay, overlay_occlusion, occlusion, frustum, brute, ideal]: [ModeFigures; 6],
    ) -> Table1Row {
        Table1Row {
            view,
            speedup_vs_brute: time_ratio(&brute, &overlay),
            speedup_vs_frustum: time_ratio(&frustum, &overlay),
            overlay_occlusion_vs_frustum: time_ratio(&frustum, &overlay_occlusion),
            occlusion_vs_frustum: time_ratio(&frustum, &occlusion),
            ideal_vs_frustum: time_ratio(&frustum, &ideal),
            overlay_over_ideal_seconds: time_ratio(&overlay, &ideal),
            overlay_over_ideal_polygons: polygon_ratio(&overlay, &ideal),
            overlay_occlusion_over_ideal_seconds: time_ratio(&overlay_occlusion, &ideal),
            overlay_occlusion_over_ideal_polygons: polygon_ratio(&overlay_occlusion, &ideal),
            overlay,
            overlay_occlusion,
            occlusion,
            frustum,
            brute,
            ideal,
        }
    }
}

/// The paper lists its views by increasing reflection: by the overlay's polygons drawn through
/// mirrors, then directly.
fn in_paper_order(rows: &mut [Table1Row]) {
    rows.sort_by_key(|r| (r.overlay.polygons_reflected, r.overlay.polygons_direct));
}

#[derive(Clone, Debug, Serialize)]
pub struct Table1 {
    pub scene: String,
    pub adapter: String,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    /// Rounds asked for, and the fewest and most a view got (short frames get more).
    pub repeats: u32,
    pub rounds: (u32, u32),
    pub scene_polygons: usize,
    pub rows: Vec<Table1Row>,
}

/// Table 1's modes, in the order of [`Table1Row::new`]'s figures.
pub const TABLE1_MODES: [FrameMode; 6] = [
    FrameMode::Overlay,
    FrameMode::OverlayOcclusion,
    FrameMode::Occlusion,
    FrameMode::Frustum,
    FrameMode::Brute,
    FrameMode::Ideal,
];

/// Measures every view in every mode: a warm-up frame each, then the median of interleaved
/// rounds (at least `repeats`; [`WalkRenderer::timed_draws`]). The occlusion modes' history is
/// the frame before at the same camera (a camera at rest; `walk` measures a moving one).
pub fn measure(
    walk: &mut WalkRenderer,
    views: &[(String, ViewSpec)],
    size: (u32, u32),
    depth: u32,
    repeats: u32,
) -> Result<Table1> {
    let near = walk.world.scene.near;
    let mut rows = Vec::new();
    let mut rounds = (u32::MAX, 0);
    for (name, view) in views {
        let camera = view.camera(size.0, size.1, near);
        let (timed, view_rounds) = walk.timed_draws(&camera, depth, &TABLE1_MODES, repeats)?;
        rounds = (rounds.0.min(view_rounds), rounds.1.max(view_rounds));
        let figures: Vec<ModeFigures> = timed.into_iter().map(ModeFigures::from_stats).collect();
        let figures: [ModeFigures; 6] = figures.try_into().expect("one per mode");
        rows.push(Table1Row::new(name.clone(), figures));
    }
    in_paper_order(&mut rows);
    Ok(Table1 {
        scene: walk.world.scene.name.clone(),
        adapter: walk.renderer.ctx.report.label(),
        width: size.0,
        height: size.1,
        depth,
        repeats,
        rounds: if rows.is_empty() { (0, 0) } else { rounds },
        scene_polygons: walk.world.scene.polygon_count(),
        rows,
    })
}

impl Table1 {
    /// The paper's overlay: geometric means of brute's and frustum's frame times over its own.
    pub fn speedups(&self) -> (f64, f64) {
        (
            geometric_mean(self.rows.iter().map(|r| r.speedup_vs_brute)),
            geometric_mean(self.rows.iter().map(|r| r.speedup_vs_frustum)),
        )
    }

    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Table 1 — {} ({} polygons), {}×{}, depth {}, {} (median of {} interleaved rounds; the occlusion modes' history: the frame before, same camera)\n\n",
            self.scene,
            self.scene_polygons,
            self.width,
            self.height,
            self.depth,
            self.adapter,
            match self.rounds {
                (a, b) if a == b => a.to_string(),
                (a, b) => format!("{a}–{b}"),
            }
        );
        s += "Polygons drawn:\n\n| view | overlay direct | through mirrors | overlay | overlay + occlusion | occlusion | frustum | brute | ideal |\n|---|---|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            let note = r.overlay.fallback.as_ref().map_or(String::new(), |f| format!(" (fallback: {f})"));
            s += &format!(
                "| {}{} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.view,
                note,
                r.overlay.polygons_direct,
                r.overlay.polygons_reflected,
                r.overlay.polygons_drawn,
                r.overlay_occlusion.polygons_drawn,
                r.occlusion.polygons_drawn,
                r.frustum.polygons_drawn,
                r.brute.polygons_drawn,
                r.ideal.polygons_drawn,
            );
        }
        s += "\nFrame ms (CPU ms), and speed-ups over frustum culling:\n\n| view | overlay | overlay + occlusion | occlusion | frustum | brute | ideal | overlay × brute | overlay × frustum | overlay + occlusion × frustum | occlusion × frustum | ÷ ideal: overlay / + occlusion (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        let ms = |f: &ModeFigures| format!("{:.1} ({:.2})", f.frame_seconds * 1e3, f.cpu_seconds * 1e3);
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} / {:.2} |\n",
                r.view,
                ms(&r.overlay),
                ms(&r.overlay_occlusion),
                ms(&r.occlusion),
                ms(&r.frustum),
                r.brute.frame_seconds * 1e3,
                r.ideal.frame_seconds * 1e3,
                r.speedup_vs_brute,
                r.speedup_vs_frustum,
                r.overlay_occlusion_vs_frustum,
                r.occlusion_vs_frustum,
                r.overlay_over_ideal_seconds,
                r.overlay_occlusion_over_ideal_seconds,
            );
        }
        let (b, f) = self.speedups();
        let mean = |v: fn(&Table1Row) -> f64| geometric_mean(self.rows.iter().map(v));
        s += &format!(
            "\nGeometric means: overlay {b:.2}× vs brute, {f:.2}× vs frustum, {:.2}× ideal's frame time; overlay + occlusion {:.2}× vs frustum, {:.2}× ideal's frame time; occlusion alone {:.2}× vs frustum; ideal {:.2}× vs frustum (the most any culling can gain here).\n\nThe paper's Table 1 (SGI Octane, 23,872 quadrilaterals, one bounce):\n\n| direct | through mirrors | drawn | s |\n|---|---|---|---|\n",
            mean(|r| r.overlay_over_ideal_seconds),
            mean(|r| r.overlay_occlusion_vs_frustum),
            mean(|r| r.overlay_occlusion_over_ideal_seconds),
            mean(|r| r.occlusion_vs_frustum),
            mean(|r| r.ideal_vs_frustum),
        );
        for (d, m, t, sec) in PAPER_TABLE1 {
            s += &format!("| {d} | {m} | {t} | {sec:.2} |\n");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figures(direct: u64, reflected: u64, seconds: f64) -> ModeFigures {
        ModeFigures {
            polygons_direct: direct,
            polygons_reflected: reflected,
            polygons_drawn: direct + reflected,
            triangles_submitted: 2 * (direct + reflected),
            frame_seconds: seconds,
            cpu_cull_seconds: 0.0,
            cpu_seconds: seconds / 4.0,
            upload_bytes: 64,
            gpu_seconds: None,
            fallback: None,
        }
    }

    fn row(view: &str, overlay: ModeFigures, brute_seconds: f64, frustum_seconds: f64) -> Table1Row {
        let (frustum, brute) = (figures(900, 300, frustum_seconds), figures(1000, 400, brute_seconds));
        let (with_occlusion, occlusion) = (figures(8, 2, 0.001), figures(30, 10, 0.0025));
        Table1Row::new(view.into(), [overlay, with_occlusion, occlusion, frustum, brute, figures(6, 2, 0.0005)])
    }

    #[test]
    fn a_row_times_the_other_modes_against_the_overlay_and_rows_follow_the_paper() {
        let r = row("v", figures(10, 2, 0.002), 0.010, 0.005);
        assert_eq!((r.speedup_vs_brute, r.speedup_vs_frustum), (5.0, 2.5));
        assert_eq!((r.brute.polygons_direct, r.frustum.polygons_direct), (1000, 900), "each mode in its place");
        assert_eq!(
            (r.ideal.polygons_direct, r.overlay_over_ideal_seconds, r.overlay_over_ideal_polygons),
            (6, 4.0, 1.5)
        );
        assert_eq!((r.overlay_occlusion.polygons_direct, r.occlusion.polygons_direct), (8, 30));
        assert_eq!((r.overlay_occlusion_vs_frustum, r.occlusion_vs_frustum, r.ideal_vs_frustum), (5.0, 2.0, 10.0));
        assert_eq!((r.overlay_occlusion_over_ideal_seconds, r.overlay_occlusion_over_ideal_polygons), (2.0, 1.25));
        let mut rows = vec![
            row("most-reflected", figures(5, 30, 0.001), 0.002, 0.002),
            row("none-more-direct", figures(40, 0, 0.001), 0.002, 0.002),
            row("none", figures(20, 0, 0.001), 0.002, 0.002),
            row("some", figures(90, 3, 0.001), 0.002, 0.002),
        ];
        in_paper_order(&mut rows);
        let order: Vec<&str> = rows.iter().map(|r| r.view.as_str()).collect();
        assert_eq!(order, ["none", "none-more-direct", "some", "most-reflected"]);
    }

    #[test]
    fn speedups_are_geometric_means_and_the_table_prints_every_figure() {
        let t = Table1 {
            scene: "hall".into(),
            adapter: "llvmpipe".into(),
            width: 320,
            height: 240,
            depth: 1,
            repeats: 3,
            rounds: (3, 9),
            scene_polygons: 1400,
            rows: vec![row("a", figures(120, 34, 0.002), 0.004, 0.003), row("b", figures(56, 7, 0.001), 0.008, 0.003)],
        };
        let (b, f) = t.speedups();
        // √(2 · 8) = 4 and √(1.5 · 3) ≈ 2.1213.
        assert!((b - 4.0).abs() < 1e-12 && (f - 4.5f64.sqrt()).abs() < 1e-12, "{b} {f}");
        let md = t.markdown();
        assert!(
            md.starts_with(
                "Table 1 — hall (1400 polygons), 320×240, depth 1, llvmpipe (median of 3–9 interleaved rounds;"
            ),
            "{md}"
        );
        assert!(md.contains("| a | 120 | 34 | 154 | 10 | 40 | 1200 | 1400 | 8 |"), "{md}");
        assert!(md.contains("| b | 56 | 7 | 63 | 10 | 40 | 1200 | 1400 | 8 |"), "{md}");
        assert!(
            md.contains("| a | 2.0 (0.50) | 1.0 (0.25) | 2.5 (0.62) | 3.0 (0.75) | 4.0 | 0.5 | 2.00 | 1.50 | 3.00 | 1.20 | 4.00 / 2.00 |"),
            "{md}"
        );
        // √(4 · 2) ≈ 2.83; overlay + occlusion 3×, occlusion 1.2× frustum's 3 ms.
        assert!(
            md.contains("Geometric means: overlay 4.00× vs brute, 2.12× vs frustum, 2.83× ideal's frame time; overlay + occlusion 3.00× vs frustum, 2.00× ideal's frame time; occlusion alone 1.20× vs frustum; ideal 6.00× vs frustum (the most any culling can gain here)."),
            "{md}"
        );
        assert!(md.contains("| 7701 | 3038 | 10739 | 0.15 |"), "{md}");
    }
}
