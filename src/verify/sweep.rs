//! Density sweeps: bake and verify a series of sampling densities, then plot bake time against
//! PVS pixel error and frame speed-up against error, marking the Pareto fronts. Bakes are
//! cached by scene hash + parameters, verify results by database + verify options.

use std::fmt::Write as _;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::{verify, Summary, VerifyOptions};
use crate::bake::{cached_bake, BakeReport, SourceChoice};
use crate::error::{Error, Result};
use crate::pvs::{BakeParams, Preset};
use crate::util::{write_atomic, ContentHasher};
use crate::walk::{PvsRuntime, WalkRenderer};

/// Bump when verify's measures or the renderer they time change, so cached sweep rows are
/// recomputed (v4: the raster frame rework changed every speed-up; v7: clusters, indirect
/// draws and the ideal frame; v8: rows keyed by the database's bytes, with a checksum).
const ROW_FORMAT: &str = "verify-rows-v8";

/// One sampling density: eye points per cell (and per back patch), pixels per face patch, face
/// grid, mirror grid and half-box grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Density {
    pub name: String,
    pub samples: u32,
    pub px_per_patch: u32,
    pub face_grid: u32,
    pub mirror_grid: u32,
    pub patch_grid: u32,
    /// Polygons per PVS cluster (0: single polygons).
    #[serde(default)]
    pub cluster: u32,
    /// Sub-texel refinement rays per texel side (0: off).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub refine: u32,
    /// Texel jitter (0: off, 1: on).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub jitter: u32,
    /// Convergence per patch (0: per face, 1: per patch).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub converge_patch: u32,
    /// Global sampling (0: off, 1: on).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub global: u32,
    /// Line-sample rays per set (0: off).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub lines: u32,
    /// Patch-border dilation (0: off, 1: on).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub dilate: u32,
    /// Eye points per back patch of map G (0: as `samples`).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub mirror_samples: u32,
    /// Eye points of the whole F bake (0: `samples` per cell).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub eye_budget: u32,
    /// Eye points of the whole G bake (0: `gsamples` per back patch).
    #[serde(default, skip_serializing_if = "crate::pvs::params::is_zero")]
    pub mirror_budget: u32,
}

impl Density {
    /// `name:samples=S,px=P,face=G,mirror=Q,patch=N,cluster=C,refine=K,jitter=J,patchconv=C,global=G,lines=L,dilate=D,gsamples=M,budget=B,gbudget=H`;
    /// omitted keys take the scene's values (samples 64, px 8; cluster, refine, jitter,
    /// patchconv, global, lines, dilate, gsamples, budget and gbudget 0 otherwise).
    pub fn parse(text: &str, scene: &crate::scene::Scene) -> Result<Density> {
        let b = &scene.bake;
        let (name, body) = text.split_once(':').unwrap_or((text, ""));
        let mut d = Density {
            name: name.to_string(),
            samples: 64,
            px_per_patch: 8,
            face_grid: b.face_grid,
            mirror_grid: b.mirror_grid,
            patch_grid: b.patch_grid,
            cluster: 0,
            refine: 0,
            jitter: 0,
            converge_patch: 0,
            global: 0,
            lines: 0,
            dilate: 0,
            mirror_samples: 0,
            eye_budget: 0,
            mirror_budget: 0,
        };
        for kv in body.split(',').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').ok_or_else(|| Error::Param {
                field: "densities",
                message: format!("'{text}': expected key=value, got '{kv}'"),
            })?;
            let v: u32 = v.trim().parse().map_err(|_| Error::Param {
                field: "densities",
                message: format!("'{text}': '{v}' is not a whole number"),
            })?;
            match k.trim() {
                "samples" => d.samples = v,
                "px" => d.px_per_patch = v,
                "face" => d.face_grid = v,
                "mirror" => d.mirror_grid = v,
                "patch" => d.patch_grid = v,
                "cluster" => d.cluster = v,
                "refine" => d.refine = v,
                "lines" => d.lines = v,
                "gsamples" => d.mirror_samples = v,
                "budget" => d.eye_budget = v,
                "gbudget" => d.mirror_budget = v,
                "dilate" if v <= 1 => d.dilate = v,
                "jitter" if v <= 1 => d.jitter = v,
                "patchconv" if v <= 1 => d.converge_patch = v,
                "global" if v <= 1 => d.global = v,
                "jitter" | "patchconv" | "global" | "dilate" => {
                    return Err(Error::Param {
                        field: "densities",
                        message: format!("'{text}': {k}={v}: expected 0 (off) or 1 (on)"),
                    })
                }
                other => {
                    return Err(Error::Param {
                        field: "densities",
                        message: format!(
                            "'{text}': unknown key '{other}' (samples, px, face, mirror, patch, cluster, refine, jitter, patchconv, global, lines, dilate, gsamples, budget, gbudget)"
                        ),
                    })
                }
            }
        }
        Ok(d)
    }

    /// The accuracy options that are on, as the sweep table shows them (`—`: none).
    pub fn options(&self) -> String {
        // (label, value, an on/off switch shown by its label alone)
        let on: Vec<String> = [
            ("c", self.cluster, false),
            ("r", self.refine, false),
            ("j", self.jitter, true),
            ("pc", self.converge_patch, true),
            ("g", self.global, true),
            ("l", self.lines, false),
            ("d", self.dilate, true),
            ("gs", self.mirror_samples, false),
            ("b", self.eye_budget, false),
            ("gb", self.mirror_budget, false),
        ]
        .iter()
        .filter(|(_, v, _)| *v != 0)
        .map(|&(k, v, switch)| if switch { k.to_string() } else { format!("{k}{v}") })
        .collect();
        if on.is_empty() {
            "—".into()
        } else {
            on.join(" ")
        }
    }

    pub fn params(&self, scene: &crate::scene::Scene) -> BakeParams {
        let mut p =
            BakeParams::preset(Preset::Paper, scene.bake.cells, self.face_grid, self.mirror_grid, self.patch_grid);
        p.face_res = self.face_grid * self.px_per_patch;
        p.max_samples = self.samples;
        p.min_samples = p.min_samples.min(self.samples);
        p.cluster_polygons = self.cluster;
        p.refine_rays = self.refine;
        p.jitter = self.jitter == 1;
        p.patch_convergence = self.converge_patch == 1;
        p.global_sampling = self.global == 1;
        p.line_rays = self.lines;
        p.dilate = self.dilate == 1;
        p.mirror_samples = self.mirror_samples;
        p.eye_budget = self.eye_budget;
        p.mirror_budget = self.mirror_budget;
        p
    }
}

/// The default series: from a quick look to the paper's densities and beyond it.
pub fn default_densities(scene: &crate::scene::Scene) -> Vec<Density> {
    [
        "s8-px4:samples=8,px=4",
        "s16-px4:samples=16,px=4",
        "s16-px8:samples=16,px=8",
        "s32-px8:samples=32,px=8",
        "paper:samples=64,px=8",
        "s64-face5:samples=64,px=8,face=5,mirror=5,patch=3",
        "clusters:samples=64,px=8,cluster=16",
        "clusters-jitter:samples=64,px=8,cluster=16,jitter=1",
        "patchconv:samples=64,px=8,cluster=16,jitter=1,patchconv=1",
        // Last session's default (64 eye points, global sampling), line samples without the
        // dilation, and the default preset (`accurate`).
        "s64-global:samples=64,px=8,cluster=16,refine=2,jitter=1,global=1",
        "lines:samples=8,px=8,cluster=16,refine=2,jitter=1,global=1,lines=256",
        "accurate:samples=64,px=8,cluster=16,refine=2,jitter=1,global=1,lines=256,dilate=1,gsamples=16,budget=800,gbudget=2000",
    ]
    .iter()
    .map(|t| Density::parse(t, scene).expect("valid built-in density"))
    .collect()
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepRow {
    pub density: Density,
    pub params: BakeParams,
    pub bake_seconds: f64,
    pub database_bytes: u64,
    pub summary: Summary,
    /// On the Pareto front of (bake time, PVS pixel error) / of (speed-up, error) / of
    /// (polygons drawn, error).
    pub pareto_bake_time: bool,
    pub pareto_speedup: bool,
    #[serde(default)]
    pub pareto_polygons: bool,
}

/// Is (x, e) dominated by another of `points` (smaller or equal in both, smaller in one)?
fn dominated(points: &[(f64, f64)], i: usize) -> bool {
    let (x, e) = points[i];
    points.iter().enumerate().any(|(j, &(xj, ej))| j != i && xj <= x && ej <= e && (xj < x || ej < e))
}

fn mark_pareto(rows: &mut [SweepRow]) {
    let front = |x: fn(&SweepRow) -> f64| {
        let points: Vec<(f64, f64)> = rows.iter().map(|r| (x(r), r.summary.pvs_pixel_error)).collect();
        (0..rows.len()).map(|i| !dominated(&points, i)).collect::<Vec<bool>>()
    };
    // A larger speed-up is better: negated, it is minimised like the others.
    let (t, s, p) =
        (front(|r| r.bake_seconds), front(|r| -r.summary.speedup_vs_brute), front(|r| r.summary.polygons_drawn));
    for (i, r) in rows.iter_mut().enumerate() {
        (r.pareto_bake_time, r.pareto_speedup, r.pareto_polygons) = (t[i], s[i], p[i]);
    }
}

/// Bakes (or reuses) and verifies every density; one progress bar over the whole sweep.
pub fn sweep(
    walk: &mut WalkRenderer,
    densities: &[Density],
    o: &VerifyOptions,
    source: SourceChoice,
    cache_dir: &Path,
    progress: bool,
) -> Result<Vec<SweepRow>> {
    let scene = &walk.world.scene;
    let bar = if progress { ProgressBar::new(densities.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("sweep {bar:30} {pos}/{len} densities  {msg}  eta {eta}").unwrap());
    let mut rows = Vec::new();
    for d in densities {
        bar.set_message(format!("{}: bake", d.name));
        let params = d.params(scene);
        let baked = cached_bake(walk.world, &params, source, cache_dir, false)?;
        let bake_seconds = baked.report.as_ref().map_or(0.0, BakeReport::seconds);
        let database_bytes = std::fs::metadata(&baked.path).map_or(0, |m| m.len());
        // Content-addressed: the database's own bytes (not its path) and every option.
        let mut key = ContentHasher::default();
        key.str(&baked.database_xxh3).str(ROW_FORMAT);
        o.hash_into(&mut key);
        let key = key.finish_hex();
        let row_cache = cache_dir.join("sweep").join(format!("{}-{}.json", scene.name, &key[..16]));
        let cached: Option<SweepRow> = if baked.from_cache {
            match read_row(&row_cache, &key) {
                Ok(r) => r,
                Err(e) => {
                    log::warn!("cached sweep row unusable, verifying again: {e}");
                    None
                }
            }
        } else {
            None
        };
        let row = match cached {
            Some(r) => r,
            None => {
                bar.set_message(format!("{}: verify", d.name));
                walk.pvs = Some(PvsRuntime::new(scene, baked.db)?);
                let summary = verify(walk, o, bake_seconds)?.summary;
                let row = SweepRow {
                    density: d.clone(),
                    params,
                    bake_seconds,
                    database_bytes,
                    summary,
                    pareto_bake_time: false,
                    pareto_speedup: false,
                    pareto_polygons: false,
                };
                write_row(&row_cache, &key, &row)?;
                row
            }
        };
        rows.push(row);
        bar.inc(1);
    }
    bar.finish_and_clear();
    mark_pareto(&mut rows);
    Ok(rows)
}

/// A cached row: a first line `{"key": …, "xxh3": …}` (the full key and the checksum of the
/// rest), then the row's JSON. Served only if both match: an edited row is verified again.
fn write_row(path: &Path, key: &str, row: &SweepRow) -> Result<()> {
    let body = serde_json::to_vec_pretty(row)
        .map_err(|e| Error::Cache { path: path.to_path_buf(), message: format!("encoding: {e}") })?;
    let head = serde_json::json!({ "key": key, "xxh3": format!("{:032x}", xxhash_rust::xxh3::xxh3_128(&body)) });
    let mut bytes = head.to_string().into_bytes();
    bytes.push(b'\n');
    bytes.extend_from_slice(&body);
    write_atomic(path, &bytes)
}

/// The row cached at `path` for `key`; `Ok(None)` if there is none. Read through the checked
/// reader (a FIFO there is an error, not a hang).
fn read_row(path: &Path, key: &str) -> Result<Option<SweepRow>> {
    let Some(bytes) = crate::util::read_optional(path)? else { return Ok(None) };
    let bad = |m: &str| Error::Cache { path: path.to_path_buf(), message: m.to_string() };
    let nl = bytes.iter().position(|&b| b == b'\n').ok_or_else(|| bad("no header line"))?;
    let head: serde_json::Value = serde_json::from_slice(&bytes[..nl]).map_err(|_| bad("header is not JSON"))?;
    let body = &bytes[nl + 1..];
    if head["key"].as_str() != Some(key) {
        return Err(bad("another key (stale entry)"));
    }
    if head["xxh3"].as_str() != Some(format!("{:032x}", xxhash_rust::xxh3::xxh3_128(body)).as_str()) {
        return Err(bad("checksum mismatch (edited or damaged)"));
    }
    serde_json::from_slice(body).map(Some).map_err(|e| bad(&format!("not a sweep row: {e}")))
}

pub fn markdown(scene: &str, rows: &[SweepRow]) -> String {
    let mut md = format!("# sweep — {scene}\n\n`*t` / `*s` / `*p`: on the Pareto front of bake time / speed-up / polygons drawn against the PVS pixel error. Options: c = polygons per cluster, r = refinement rays per texel side, j = texel jitter, pc = per-patch convergence, g = global sampling, l = line-sample rays per set, d = patch-border dilation, gs = eye points per back patch of G, b = eye points of the whole F bake, gb = of the whole G bake.\n\n| density | samples | px/patch | face | mirror | patch | options | bake s | DB MB | PVS px error | worst view | F miss | G miss | unexplained | FLIP | polygons drawn | × brute | × frustum | ÷ ideal (time) | + occlusion × frustum | occlusion error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let d = &r.density;
        let s = &r.summary;
        let _ = writeln!(
            md,
            "| {}{}{}{} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.4} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1e} |",
            d.name,
            if r.pareto_bake_time { " *t" } else { "" },
            if r.pareto_speedup { " *s" } else { "" },
            if r.pareto_polygons { " *p" } else { "" },
            d.samples,
            d.px_per_patch,
            d.face_grid,
            d.mirror_grid,
            d.patch_grid,
            d.options(),
            r.bake_seconds,
            r.database_bytes as f64 / 1e6,
            s.pvs_pixel_error,
            s.pvs_pixel_error_worst,
            s.set_miss_rate,
            s.mirror_set_miss_rate,
            s.unexplained_mismatch_rate,
            s.flip_mean,
            s.polygons_drawn,
            s.speedup_vs_brute,
            s.speedup_vs_frustum,
            s.overlay_over_ideal_seconds,
            s.overlay_occlusion_vs_frustum,
            s.occlusion_error
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cached_row_is_served_only_with_its_key_and_checksum() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("row.json");
        let s = scene();
        let row = SweepRow {
            density: Density::parse("x", &s).unwrap(),
            params: Density::parse("x", &s).unwrap().params(&s),
            bake_seconds: 2.5,
            database_bytes: 0,
            summary: Summary::default(),
            pareto_bake_time: false,
            pareto_speedup: false,
            pareto_polygons: false,
        };
        write_row(&p, "k1", &row).unwrap();
        assert!(read_row(&p, "k1").unwrap().is_some());
        assert!(read_row(&p, "k2").unwrap_err().to_string().contains("another key"));
        // An edited figure: the checksum no longer holds.
        let text = std::fs::read_to_string(&p).unwrap();
        let edited = text.replacen("\"bake_seconds\": ", "\"bake_seconds\": 1", 1);
        assert_ne!(edited, text);
        std::fs::write(&p, edited).unwrap();
        assert!(read_row(&p, "k1").unwrap_err().to_string().contains("checksum"));
        assert!(read_row(&d.path().join("none.json"), "k1").unwrap().is_none());
    }

    fn scene() -> crate::scene::Scene {
        crate::scene::bundled("two-mirrors")
    }

    #[test]
    fn the_accurate_density_is_the_default_preset() {
        let s = scene();
        let d = default_densities(&s).into_iter().find(|d| d.name == "accurate").expect("an accurate row");
        let mut want = BakeParams::for_scene(Preset::Accurate, &s);
        // The sweep's rows differ from the preset only in the convergence floor they share.
        want.min_samples = d.params(&s).min_samples;
        assert_eq!(d.params(&s), want);
    }

    #[test]
    fn densities_parse_with_the_scene_defaults_and_reject_unknown_keys() {
        let s = scene();
        let d = Density::parse("q:samples=12,px=4", &s).unwrap();
        assert_eq!((d.name.as_str(), d.samples, d.px_per_patch, d.face_grid), ("q", 12, 4, s.bake.face_grid));
        let p = d.params(&s);
        assert_eq!((p.max_samples, p.face_res), (12, 4 * s.bake.face_grid));
        assert!(p.validate().is_ok());
        assert!(Density::parse("q:speed=3", &s).unwrap_err().to_string().contains("unknown key"));
        assert!(Density::parse("q:samples=x", &s).is_err());
        assert_eq!(default_densities(&s).len(), 12);
        assert_eq!(Density::parse("x:cluster=16,refine=2,jitter=1", &s).unwrap().options(), "c16 r2 j");
    }

    #[test]
    fn pareto_front_keeps_only_undominated_rows() {
        let s = scene();
        let row = |name: &str, t: f64, e: f64, sp: f64| SweepRow {
            density: Density::parse(name, &s).unwrap(),
            params: Density::parse(name, &s).unwrap().params(&s),
            bake_seconds: t,
            database_bytes: 0,
            summary: Summary { pvs_pixel_error: e, speedup_vs_brute: sp, ..Default::default() },
            pareto_bake_time: false,
            pareto_speedup: false,
            pareto_polygons: false,
        };
        let mut rows =
            vec![row("a", 1.0, 0.1, 2.0), row("b", 2.0, 0.05, 2.5), row("c", 3.0, 0.2, 1.0), row("d", 2.0, 0.05, 2.5)];
        mark_pareto(&mut rows);
        let t: Vec<bool> = rows.iter().map(|r| r.pareto_bake_time).collect();
        assert_eq!(t, [true, true, false, true], "c is dominated by a and b; b and d tie");
        let sp: Vec<bool> = rows.iter().map(|r| r.pareto_speedup).collect();
        assert_eq!(sp, [false, true, false, true]);
        // Polygons drawn: all 0 here, so the least error wins (b and d tie).
        let p: Vec<bool> = rows.iter().map(|r| r.pareto_polygons).collect();
        assert_eq!(p, [false, true, false, true]);
        let svg = crate::verify::plot::plot_svg(
            "t",
            "x",
            "y",
            &rows
                .iter()
                .map(|r| (r.bake_seconds, r.summary.pvs_pixel_error, r.density.name.clone(), r.pareto_bake_time))
                .collect::<Vec<_>>(),
        );
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<circle").count(), 4);
    }
}
