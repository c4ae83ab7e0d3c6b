use crate::cli::io::outln;
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;

use crate::cli::parse::{check_count, check_threshold, parse_size};
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, Renderer};
use crate::output::guard::{check_outputs, pvs_inputs, scene_inputs, Output};
use crate::output::write::FolderUnit;
use crate::output::write_json_report;
use crate::util::write_atomic;
use crate::verify::{verify, write_worst_view_images, VerifyOptions, VerifyReport};
use crate::walk::{PvsRuntime, WalkRenderer};
use crate::world::{PrepareOptions, World};

#[derive(Args, Debug)]
pub struct VerifyArgs {
    pub manifest: PathBuf,
    /// The PVS database (`mirrorvis bake`); its `.json` sidecar gives the bake time.
    #[arg(long)]
    pub pvs: PathBuf,
    /// Seeded random views in the view region, on top of the named ones.
    #[arg(long, default_value_t = 4)]
    pub views: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value = "320x240")]
    pub size: String,
    /// Sampled beams of F and of G for the set miss rates.
    #[arg(long, default_value_t = 64)]
    pub set_samples: u32,
    #[arg(long, default_value_t = 4096)]
    pub rays_per_beam: u32,
    /// Timed rounds per view at least (one frame of every mode each, interleaved; median).
    #[arg(long, default_value_t = 3)]
    pub repeats: u32,
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write report.md here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Fail (exit 1) above these.
    #[arg(long)]
    pub max_pvs_pixel_error: Option<f64>,
    /// The same bound on the worst single view.
    #[arg(long)]
    pub max_pvs_pixel_error_worst: Option<f64>,
    #[arg(long)]
    pub max_set_miss_rate: Option<f64>,
    #[arg(long)]
    pub max_mirror_set_miss_rate: Option<f64>,
    #[arg(long)]
    pub max_unexplained_mismatch_rate: Option<f64>,
    /// Mean over views of the largest per-layer share the tracer classifies `real` (overlay vs
    /// tracer): the gate that holds on real scenes (ties and edges excluded).
    #[arg(long)]
    pub max_real_mismatch_rate: Option<f64>,
    /// The same for brute force vs tracer.
    #[arg(long)]
    pub max_raster_real_rate: Option<f64>,
    /// Mean over views of the largest per-layer `pvs` share (a polygon the baked set lacks).
    #[arg(long)]
    pub max_pvs_class_rate: Option<f64>,
    #[arg(long)]
    pub max_flip_mean: Option<f64>,
    /// Fail where an occlusion-culled frame dropped a visible polygon on more than this share of
    /// a view's pixels (`occlusion_error`; 0 expects none).
    #[arg(long)]
    pub max_occlusion_error: Option<f64>,
    /// Fail below this speed-up of overlay over brute force.
    #[arg(long)]
    pub min_speedup_vs_brute: Option<f64>,
}

fn markdown(r: &VerifyReport) -> String {
    let s = &r.summary;
    let mut md = format!(
        "# verify — {}\n\n| measure | value |\n|---|---|\n| PVS pixel error (overlay vs brute) | {:.2e} |\n| F set miss rate (by rays) | {:.2e} |\n| G set miss rate (by rays) | {:.2e} |\n| F overestimation | {:.3} |\n| unexplained ID mismatch vs tracer (3x3 rule) | {:.2e} |\n| real mismatch vs tracer (overlay / brute) | {:.2e} / {:.2e} |\n| pvs-class mismatch vs tracer | {:.2e} |\n| FLIP mean vs tracer | {:.4} |\n| speed-up vs brute / frustum | {:.2} / {:.2} |\n| views | {} |\n| bake seconds | {:.1} |\n",
        r.scene, s.pvs_pixel_error, s.set_miss_rate, s.mirror_set_miss_rate, s.overestimation, s.unexplained_mismatch_rate, s.real_mismatch_rate, s.raster_real_rate, s.pvs_class_rate, s.flip_mean, s.speedup_vs_brute, s.speedup_vs_frustum, s.views, s.bake_seconds
    );
    let _ = writeln!(
        md,
        "| overlay ÷ ideal: frame time / polygons drawn | {:.2} / {:.2} |\n| overlay CPU per frame, worst view | {:.3} ms |",
        s.overlay_over_ideal_seconds,
        s.overlay_over_ideal_polygons,
        s.overlay_cpu_seconds_max * 1e3
    );
    let _ = writeln!(
        md,
        "| occlusion error: pixels a dropped visible polygon changed (worst view) / ties (mean) | {:.2e} / {:.2e} |\n| overlay + occlusion × frustum / ÷ ideal (frame time) | {:.2} / {:.2} |\n| occlusion alone × frustum | {:.2} |\n| overlay + occlusion CPU per frame, worst view | {:.3} ms |",
        s.occlusion_error,
        s.occlusion_tie_rate,
        s.overlay_occlusion_vs_frustum,
        s.overlay_occlusion_over_ideal_seconds,
        s.occlusion_vs_frustum,
        s.overlay_occlusion_cpu_seconds_max * 1e3
    );
    let _ = writeln!(
        md,
        "| PVS pixel error, worst view | {:.2e} ({}) |\n| hole pixels: background / farther (mean), worst view | {:.2e} / {:.2e}, {:.2e} |",
        s.pvs_pixel_error_worst, s.pvs_pixel_error_worst_view, s.holes.hole_background, s.holes.hole_farther, s.hole_worst
    );
    md += "\n| view | PVS px error | total unexplained L0 / L1 | raster unexplained L0 / L1 | total tie / edge / pvs / real | raster tie / edge / real | FLIP | overlay / frustum / brute / ideal ms | overlay + occlusion / occlusion ms | overlay CPU ms | polygons overlay / frustum / brute / ideal | polygons overlay + occlusion / occlusion |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    let classes = |c: &crate::compare::FrameComparison, pvs: bool| {
        c.classes.as_ref().map_or("-".to_string(), |cl| {
            let t = cl.totals();
            if pvs {
                format!("{} / {} / {} / {}", t.tie, t.edge, t.pvs, t.real)
            } else {
                format!("{} / {} / {}", t.tie, t.edge, t.real)
            }
        })
    };
    let l = |c: &crate::compare::FrameComparison, k: usize| c.layers.get(k).map_or(0.0, |l| l.unexplained_rate);
    let mut views: Vec<_> = r.views.iter().collect();
    views.sort_by(|a, b| b.errors.pvs_pixel_error.total_cmp(&a.errors.pvs_pixel_error));
    for v in views {
        let _ = writeln!(
            md,
            "| {}{} | {:.2e} | {:.1e} / {:.1e} | {:.1e} / {:.1e} | {} | {} | {:.4} | {:.1} / {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {:.3} | {} / {} / {} / {} | {} / {} |",
            v.view,
            v.fallback.as_ref().map_or(String::new(), |f| format!(" ({f})")),
            v.errors.pvs_pixel_error,
            l(&v.errors.total, 0),
            l(&v.errors.total, 1),
            l(&v.errors.raster, 0),
            l(&v.errors.raster, 1),
            classes(&v.errors.total, true),
            classes(&v.errors.raster, false),
            v.errors.total.flip_mean,
            v.overlay_seconds * 1e3,
            v.frustum_seconds * 1e3,
            v.brute_seconds * 1e3,
            v.ideal_seconds * 1e3,
            v.overlay_occlusion_seconds * 1e3,
            v.occlusion_seconds * 1e3,
            v.overlay_cpu_seconds * 1e3,
            v.polygons_overlay,
            v.polygons_frustum,
            v.polygons_brute,
            v.polygons_ideal,
            v.polygons_overlay_occlusion,
            v.polygons_occlusion
        );
    }
    for (title, sets) in [("F", &r.direct_sets), ("G", &r.mirror_sets)] {
        let mut worst: Vec<_> = sets.iter().filter(|s| s.miss_rate > 0.0).collect();
        worst.sort_by(|a, b| b.miss_rate.total_cmp(&a.miss_rate));
        let _ = writeln!(md, "\n## Worst sampled {title} beams\n\n| beam | rays | miss rate | missed polygons (rays; pixels in the test views) |\n|---|---|---|---|");
        for s in worst.iter().take(10) {
            let missed: Vec<String> =
                s.missed.iter().zip(&s.missed_pixels).map(|((id, n), px)| format!("{id} ({n}; {px} px)")).collect();
            let _ = writeln!(md, "| {} | {} | {:.3} | {} |", s.beam, s.rays_hitting, s.miss_rate, missed.join(", "));
        }
    }
    md
}

pub fn run(a: VerifyArgs) -> Result<()> {
    let mut inputs = scene_inputs(&a.manifest);
    inputs.extend(pvs_inputs(&a.pvs));
    let mut outputs: Vec<Output> = a.json.iter().map(|j| Output::report("json", j)).collect();
    outputs.extend(a.report.iter().map(|d| Output::folder("report", d)));
    check_outputs(&inputs, &outputs)?;
    let size = parse_size(&a.size)?;
    check_count("--set-samples", a.set_samples, 1 << 20)?;
    check_count("--rays-per-beam", a.rays_per_beam, 1 << 24)?;
    check_count("--repeats", a.repeats, super::table1_cmd::MAX_REPEATS)?;
    if a.views > 100_000 {
        return Err(Error::Usage(format!("--views {}: at most 100000 random views", a.views)));
    }
    for (flag, v) in [
        ("--max-pvs-pixel-error", a.max_pvs_pixel_error),
        ("--max-pvs-pixel-error-worst", a.max_pvs_pixel_error_worst),
        ("--max-set-miss-rate", a.max_set_miss_rate),
        ("--max-mirror-set-miss-rate", a.max_mirror_set_miss_rate),
        ("--max-unexplained-mismatch-rate", a.max_unexplained_mismatch_rate),
        ("--max-flip-mean", a.max_flip_mean),
        ("--max-occlusion-error", a.max_occlusion_error),
        ("--min-speedup-vs-brute", a.min_speedup_vs_brute),
    ] {
        check_threshold(flag, v)?;
    }
    crate::budget::check_frame("size", size.0, size.1, 2)?;
    // The tolerances every view is classified with, checked before any work.
    crate::compare::tolerance::Tolerances::classify_beside(&a.manifest)?;
    let world = World::load(&a.manifest, &PrepareOptions::default())?;
    let pvs = PvsRuntime::load(&world.scene, &a.pvs)?;
    let bake_seconds =
        crate::bake::BakeReport::read_sidecar(&a.pvs, &crate::util::read_input(&a.pvs)?)?.map_or(0.0, |r| r.seconds());
    let report_unit =
        a.report.as_deref().map(|d| FolderUnit::begin("report", d, &["report.md", "views"])).transpose()?;
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new()?, &world)?, Some(pvs));
    let o = VerifyOptions {
        random_views: a.views,
        seed: a.seed,
        size,
        set_samples: a.set_samples,
        rays_per_beam: a.rays_per_beam,
        repeats: a.repeats,
    };
    let r = verify(&mut walk, &o, bake_seconds)?;
    let md = markdown(&r);
    outln!("{md}");
    if let Some(j) = &a.json {
        write_json_report(j, &r)?;
    }
    if let Some(unit) = report_unit {
        let d = unit.path();
        let mut md = md.clone();
        md += "\n## Worst views\n\nEach: overlay | brute force | ray tracer | ID differences of overlay against brute force, direct and reflected layer, coloured by class (magenta: pvs, a polygon the set lacks; red: real; yellow: edge; blue: tie).\n\n";
        for (view, file) in write_worst_view_images(&r, d, 3)? {
            md += &format!("### {view}\n\n![{view}]({file})\n\n");
        }
        write_atomic(&d.join("report.md"), md.as_bytes())?;
        unit.commit()?;
    }
    let s = &r.summary;
    let mut failures = Vec::new();
    for (name, value, max) in [
        ("pvs_pixel_error", s.pvs_pixel_error, a.max_pvs_pixel_error),
        ("pvs_pixel_error_worst", s.pvs_pixel_error_worst, a.max_pvs_pixel_error_worst),
        ("set_miss_rate", s.set_miss_rate, a.max_set_miss_rate),
        ("mirror_set_miss_rate", s.mirror_set_miss_rate, a.max_mirror_set_miss_rate),
        ("unexplained_mismatch_rate", s.unexplained_mismatch_rate, a.max_unexplained_mismatch_rate),
        ("real_mismatch_rate", s.real_mismatch_rate, a.max_real_mismatch_rate),
        ("raster_real_rate", s.raster_real_rate, a.max_raster_real_rate),
        ("pvs_class_rate", s.pvs_class_rate, a.max_pvs_class_rate),
        ("flip_mean", s.flip_mean, a.max_flip_mean),
        ("occlusion_error", s.occlusion_error, a.max_occlusion_error),
    ] {
        if let Some(max) = max {
            // (A NaN bound was refused above; a NaN measure fails any bound.)
            if value.is_nan() || value > max {
                failures.push(format!("{name} {value:.3e} > {max:.3e}"));
            }
        }
    }
    if let Some(min) = a.min_speedup_vs_brute {
        if s.speedup_vs_brute < min {
            failures.push(format!("speedup_vs_brute {:.2} < {min:.2}", s.speedup_vs_brute));
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(Error::Usage(format!("verify of {} failed: {}", a.pvs.display(), failures.join("; "))))
    }
}
