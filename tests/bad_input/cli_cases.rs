//! Bad command-line values: sizes, depths, counts, NaN/∞/negative, values whose allocation or
//! work would be unbounded. Each runs against a small generated scene copied into the case.

use super::harness::{scene_text, Case};

/// `args` on a copy of mirror-45 (`{d}/scene.toml`, appended as the manifest).
fn m45(name: &str, args: &str, expect: &[&str]) -> Case {
    Case::new(name, &format!("{args} {{d}}/scene.toml"), expect).file("scene.toml", scene_text("mirror-45"))
}

/// `args` on a copy of two-mirrors (it has a camera path, `down`).
fn two(name: &str, args: &str, expect: &[&str]) -> Case {
    Case::new(name, &format!("{args} {{d}}/scene.toml"), expect).file("scene.toml", scene_text("two-mirrors"))
}

const T: &str = "trace --view front --size 16x12 --out {d}/o";
const B: &str = "bake --preset fast --source ray --out {d}/db.pvs";

pub fn cases() -> Vec<Case> {
    let mut v = vec![
        // trace: depth, size, camera.
        m45("trace-depth-u32-max", &format!("{T} --depth 4294967295"), &["--depth", "4294967295"]),
        m45("trace-depth-1e6", &format!("{T} --depth 1000000"), &["--depth"]),
        m45("trace-depth-negative", &format!("{T} --depth -1"), &["--depth"]),
        m45("trace-depth-float", &format!("{T} --depth 1.5"), &["--depth"]),
        m45("trace-size-zero", "trace --view front --size 0x10 --out {d}/o", &["--size"]),
        m45("trace-size-huge", "trace --view front --size 100000x100000 --out {d}/o", &["--size"]),
        m45("trace-size-negative", "trace --view front --size -5x5 --out {d}/o", &["--size"]),
        m45("trace-size-garbage", "trace --view front --size axb --out {d}/o", &["--size"]),
        m45("trace-size-one-number", "trace --view front --size 640 --out {d}/o", &["--size"]),
        m45("trace-size-u32-overflow", "trace --view front --size 4294967296x2 --out {d}/o", &["--size"]),
        m45(
            "trace-size-over-memory",
            "trace --view front --size 16384x16384 --depth 32 --out {d}/o",
            &["--size", "limit"],
        ),
        m45("trace-vfov-nan", "trace --eye 0,0,4 --target 0,0,0 --vfov NaN --size 8x8 --out {d}/o", &["vfov"]),
        m45("trace-vfov-inf", "trace --eye 0,0,4 --target 0,0,0 --vfov inf --size 8x8 --out {d}/o", &["vfov"]),
        m45("trace-vfov-zero", "trace --eye 0,0,4 --target 0,0,0 --vfov 0 --size 8x8 --out {d}/o", &["vfov"]),
        m45("trace-vfov-180", "trace --eye 0,0,4 --target 0,0,0 --vfov 180 --size 8x8 --out {d}/o", &["vfov"]),
        m45("trace-vfov-negative", "trace --eye 0,0,4 --target 0,0,0 --vfov=-30 --size 8x8 --out {d}/o", &["vfov"]),
        m45("trace-eye-nan", "trace --eye 0,nan,4 --target 0,0,0 --size 8x8 --out {d}/o", &["--eye"]),
        m45("trace-eye-inf", "trace --eye 0,inf,4 --target 0,0,0 --size 8x8 --out {d}/o", &["--eye"]),
        m45(
            "trace-eye-1e30",
            "trace --eye 1e30,1e30,1e30 --target 0,0,0 --size 8x8 --out {d}/o",
            &["eye", "too large"],
        ),
        m45("trace-eye-two-numbers", "trace --eye 1,2 --target 0,0,0 --size 8x8 --out {d}/o", &["--eye"]),
        m45("trace-target-garbage", "trace --eye 0,0,4 --target x,y,z --size 8x8 --out {d}/o", &["--target"]),
        m45(
            "trace-target-equals-eye",
            "trace --eye 0,0,4 --target 0,0,4 --size 8x8 --out {d}/o",
            &["target equals eye"],
        ),
        m45("trace-up-zero", "trace --eye 0,0,4 --target 0,0,0 --up 0,0,0 --size 8x8 --out {d}/o", &["up"]),
        m45("trace-up-parallel", "trace --eye 0,0,4 --target 0,0,0 --up 0,0,1 --size 8x8 --out {d}/o", &["up"]),
        m45("trace-up-nan", "trace --eye 0,0,4 --target 0,0,0 --up nan,1,0 --size 8x8 --out {d}/o", &["--up"]),
        m45("trace-unknown-view", "trace --view nope --out {d}/o", &["no view named 'nope'"]),
        m45("trace-unknown-bvh", "trace --view front --bvh nope --out {d}/o", &["--bvh"]),
        m45("trace-no-camera", "trace --out {d}/o", &["--view"]),
        // render: the checks come before the GPU is touched.
        m45("render-depth-5", "render --view front --size 16x12 --depth 5 --out {d}/o", &["--depth"]),
        m45("render-depth-u32-max", "render --view front --size 16x12 --depth 4294967295 --out {d}/o", &["--depth"]),
        m45("render-overlay-without-pvs", "render --view front --size 16x12 --mode overlay --out {d}/o", &["--pvs"]),
        m45("render-unknown-mode", "render --view front --mode fast --out {d}/o", &["--mode"]),
        m45("render-pvs-missing", "render --view front --size 16x12 --pvs {d}/nope.pvs --out {d}/o", &["nope.pvs"]),
        // bake: densities, sample counts, convergence, budgets.
        m45("bake-cells-u32-max", &format!("{B} --cells 4294967295x1x1"), &["--cells", "4294967295"]),
        m45("bake-cells-100000", &format!("{B} --cells 100000x1x1"), &["--cells"]),
        m45("bake-cells-product", &format!("{B} --cells 1024x1024x1024"), &["--cells", "limit"]),
        m45("bake-cells-zero", &format!("{B} --cells 0x1x1"), &["--cells"]),
        m45("bake-cells-two-axes", &format!("{B} --cells 2x2"), &["--cells"]),
        m45("bake-cells-garbage", &format!("{B} --cells axbxc"), &["--cells"]),
        m45("bake-cells-negative", &format!("{B} --cells=-1x1x1"), &["--cells"]),
        m45(
            "bake-mirror-grid-max-patch-grid-max",
            &format!("{B} --mirror-grid 256 --patch-grid 64"),
            &["--mirror-grid", "limit"],
        ),
        m45("bake-refine-one", &format!("{B} --refine 1"), &["--refine 1 ", "2..=8"]),
        m45("bake-refine-nine", &format!("{B} --refine 9"), &["--refine 9 ", "2..=8"]),
        m45("bake-cluster-4097", &format!("{B} --cluster 4097"), &["--cluster 4097 "]),
        m45("bake-mirror-grid-zero", &format!("{B} --mirror-grid 0"), &["--mirror-grid"]),
        m45("bake-mirror-grid-257", &format!("{B} --mirror-grid 257"), &["--mirror-grid"]),
        m45("bake-patch-grid-65", &format!("{B} --patch-grid 65"), &["--patch-grid"]),
        m45("bake-patch-grid-zero", &format!("{B} --patch-grid 0"), &["--patch-grid"]),
        m45("bake-face-grid-zero", &format!("{B} --face-grid 0"), &["--face-grid"]),
        m45("bake-face-grid-u32-max", &format!("{B} --face-grid 4294967295"), &["--face-grid"]),
        m45("bake-face-res-not-multiple", &format!("{B} --face-grid 10 --face-res 7"), &["--face-res"]),
        m45("bake-face-res-zero", &format!("{B} --face-res 0"), &["--face-res"]),
        m45("bake-face-res-u32-max", &format!("{B} --face-res 4294967295"), &["--face-res"]),
        m45("bake-face-res-above-4096", &format!("{B} --face-grid 1 --face-res 8192"), &["--face-res", "4096"]),
        m45("bake-min-samples-zero", &format!("{B} --min-samples 0"), &["--min-samples"]),
        m45("bake-min-above-max", &format!("{B} --min-samples 10 --max-samples 5"), &["--min-samples"]),
        m45("bake-max-samples-u32-max", &format!("{B} --max-samples 4294967295"), &["--max-samples"]),
        m45("bake-stop-after-zero", &format!("{B} --stop-after 0"), &["--stop-after"]),
        m45("bake-stop-after-u32-max", &format!("{B} --stop-after 4294967295"), &["--stop-after"]),
        m45("bake-stop-growth-nan", &format!("{B} --stop-growth NaN"), &["--stop-growth"]),
        m45("bake-stop-growth-negative", &format!("{B} --stop-growth=-0.5"), &["--stop-growth"]),
        m45("bake-stop-growth-one", &format!("{B} --stop-growth 1"), &["--stop-growth"]),
        m45("bake-stop-growth-inf", &format!("{B} --stop-growth inf"), &["--stop-growth"]),
        m45("bake-unknown-source", "bake --source cpu --out {d}/db.pvs", &["--source"]),
        m45("bake-unknown-preset", "bake --preset huge --out {d}/db.pvs", &["--preset"]),
        m45("bake-seed-negative", "bake --seed=-1 --out {d}/db.pvs", &["--seed"]),
        // walk / table1 / verify / sweep / demo: counts checked before the GPU.
        two("walk-size-zero", "walk --path down --mode brute --size 0x0 --out {d}/w", &["--size"]),
        two("walk-depth-5", "walk --path down --mode brute --depth 5 --size 8x8 --out {d}/w", &["--depth"]),
        two(
            "walk-sheet-frames-zero",
            "walk --path down --mode brute --sheet-frames 0 --size 8x8 --out {d}/w",
            &["--sheet-frames"],
        ),
        two("walk-unknown-path", "walk --path nowhere --mode brute --out {d}/w", &["paths: down"]),
        two("walk-overlay-without-pvs", "walk --path down --size 8x8 --out {d}/w", &["--pvs"]),
        two("table1-repeats-zero", "table1 --pvs {d}/x.pvs --repeats 0 --size 8x8", &["--repeats"]),
        two("table1-repeats-huge", "table1 --pvs {d}/x.pvs --repeats 4294967295 --size 8x8", &["--repeats"]),
        two("table1-depth-5", "table1 --pvs {d}/x.pvs --depth 5 --size 8x8", &["--depth"]),
        two("table1-size-zero", "table1 --pvs {d}/x.pvs --size 0x8", &["--size"]),
        two("verify-set-samples-zero", "verify --pvs {d}/x.pvs --set-samples 0 --size 8x8", &["--set-samples"]),
        two("verify-rays-per-beam-zero", "verify --pvs {d}/x.pvs --rays-per-beam 0 --size 8x8", &["--rays-per-beam"]),
        two(
            "verify-rays-per-beam-huge",
            "verify --pvs {d}/x.pvs --rays-per-beam 4294967295 --size 8x8",
            &["--rays-per-beam"],
        ),
        two("verify-repeats-zero", "verify --pvs {d}/x.pvs --repeats 0 --size 8x8", &["--repeats"]),
        two("verify-views-huge", "verify --pvs {d}/x.pvs --views 4294967295 --size 8x8", &["--views"]),
        two(
            "verify-threshold-nan",
            "verify --pvs {d}/x.pvs --max-set-miss-rate NaN --size 8x8",
            &["--max-set-miss-rate"],
        ),
        two("verify-threshold-inf", "verify --pvs {d}/x.pvs --max-flip-mean inf --size 8x8", &["--max-flip-mean"]),
        two(
            "verify-speedup-nan",
            "verify --pvs {d}/x.pvs --min-speedup-vs-brute NaN --size 8x8",
            &["--min-speedup-vs-brute"],
        ),
        two("verify-size-garbage", "verify --pvs {d}/x.pvs --size big", &["--size"]),
        two("sweep-densities-garbage", "sweep --densities x:samples", &["--densities"]),
        two("sweep-densities-budget", "sweep --densities x:mirror=256,patch=64", &["limit"]),
        two("sweep-densities-zero", "sweep --densities x:samples=0", &["samples"]),
        two("sweep-size-zero", "sweep --size 0x0", &["--size"]),
        two("sweep-set-samples-zero", "sweep --set-samples 0", &["--set-samples"]),
        Case::new("demo-size-zero", "demo --size 0x0 --manifest {d}/scene.toml --out {d}/o", &["--size"])
            .file("scene.toml", scene_text("mirror-45")),
        Case::new(
            "demo-table-size-zero",
            "demo --table-size 0x0 --manifest {d}/scene.toml --out {d}/o",
            &["--table-size"],
        )
        .file("scene.toml", scene_text("mirror-45")),
        Case::new("no-subcommand", "", &["Usage"]),
        Case::new("unknown-subcommand", "explode", &["explode"]),
        Case::new("manifest-missing", "scene {d}/nope.toml", &["nope.toml"]),
        Case::new("manifest-is-a-folder", "scene {d}", &["{d}"]),
        Case::new("inspect-missing", "inspect {d}/nope.pvs", &["nope.pvs"]),
        Case::new("snapshot-spec-missing", "snapshot {d}/scene.toml --spec {d}/nope.toml", &["nope.toml"])
            .file("scene.toml", scene_text("mirror-45")),
    ];
    // An empty value (`--size=`) is named like any other bad size.
    v.push(
        Case::new("trace-size-empty", "trace --view front --out {d}/o {d}/scene.toml", &["--size"])
            .arg("--size=")
            .file("scene.toml", scene_text("mirror-45")),
    );
    v
}
