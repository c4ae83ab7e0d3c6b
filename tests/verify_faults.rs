//! The verification suite must catch faults: each injected fault (dropped PVS entries, patch
//! index shifted by one, the wrong mirror patch, no stencil clip) drives a `verify` summary
//! measure past the thresholds that the fault-free pipeline passes.

mod common;

use mirrorvis::bake::{bake_with, SourceChoice};
use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::pvs::{BakeParams, Preset};
use mirrorvis::verify::{verify, Summary, VerifyOptions};
use mirrorvis::walk::{Fault, PvsRuntime, WalkRenderer};

/// Thresholds a CI would set from the fault-free run: twice its error, and at least these.
fn exceeds(s: &Summary, base: &Summary) -> Vec<&'static str> {
    let mut out = Vec::new();
    if s.pvs_pixel_error > (2.0 * base.pvs_pixel_error).max(1e-3) {
        out.push("pvs_pixel_error");
    }
    if s.unexplained_mismatch_rate > (2.0 * base.unexplained_mismatch_rate).max(1e-3) {
        out.push("unexplained_mismatch_rate");
    }
    if s.flip_mean > (2.0 * base.flip_mean).max(2e-3) {
        out.push("flip_mean");
    }
    if s.set_miss_rate > (2.0 * base.set_miss_rate).max(0.02) {
        out.push("set_miss_rate");
    }
    if s.mirror_set_miss_rate > (2.0 * base.mirror_set_miss_rate).max(0.02) {
        out.push("mirror_set_miss_rate");
    }
    out
}

#[test]
fn verify_flags_every_injected_fault() {
    let world = common::world("paper-hall");
    let p = BakeParams::for_scene(Preset::Fast, &world.scene);
    let (db, _) = bake_with(&world, &p, SourceChoice::Ray, false).unwrap();
    let pvs = PvsRuntime::new(&world.scene, db).unwrap();
    let mut walk = WalkRenderer::new(&world, Renderer::new(GpuContext::new().unwrap(), &world).unwrap(), Some(pvs));
    let o =
        VerifyOptions { random_views: 2, seed: 5, size: (160, 120), set_samples: 32, rays_per_beam: 1024, repeats: 1 };
    let base = verify(&mut walk, &o, 0.0).unwrap().summary;
    eprintln!("fault-free: {base:?}");
    assert!(exceeds(&base, &base).is_empty());
    let faults: [(&str, Option<Fault>, bool); 5] = [
        ("drop 10 % of PVS entries", Some(Fault::DropEntries(0.1)), false),
        ("drop 2 % of PVS entries", Some(Fault::DropEntries(0.02)), false),
        ("patch index shifted by one", Some(Fault::ShiftPatch), false),
        ("wrong mirror patch", Some(Fault::WrongMirrorPatch), false),
        ("no stencil clip", None, true),
    ];
    for (name, fault, skip_stencil) in faults {
        walk.pvs.as_mut().unwrap().fault = fault;
        walk.renderer.fault_skip_stencil_clip = skip_stencil;
        let s = verify(&mut walk, &o, 0.0).unwrap().summary;
        let flagged = exceeds(&s, &base);
        eprintln!(
            "{name}: flagged by {flagged:?} (pvs {:.2e}, unexplained {:.2e}, flip {:.4})",
            s.pvs_pixel_error, s.unexplained_mismatch_rate, s.flip_mean
        );
        assert!(!flagged.is_empty(), "{name} was not caught: {s:?}");
    }
}
