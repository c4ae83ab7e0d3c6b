//! The fuzz targets' bodies (`mirrorvis::fuzzing`, the same functions `fuzz/` runs under
//! libFuzzer) on a stable toolchain: real inputs, then seeded byte-level mutations of them
//! (flips, truncations, splices, random bytes), a bounded number per target. Not a substitute
//! for coverage-guided fuzzing (see fuzz/README.md), but every CI run exercises every target.

mod common;

use mirrorvis::util::Rng;

fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.next_u32() % 8 {
        let n = v.len().max(1);
        match rng.next_u32() % 5 {
            0 if !v.is_empty() => {
                let i = rng.next_u32() as usize % n;
                v[i] ^= 1 << (rng.next_u32() % 8);
            }
            1 => v.truncate(rng.next_u32() as usize % n),
            2 => {
                let i = rng.next_u32() as usize % n;
                v.insert(i.min(v.len()), rng.next_u32() as u8);
            }
            3 if v.len() > 2 => {
                let (a, b) = (rng.next_u32() as usize % v.len(), rng.next_u32() as usize % v.len());
                let chunk: Vec<u8> = v[a.min(b)..a.max(b)].to_vec();
                let at = rng.next_u32() as usize % v.len();
                v.splice(at..at, chunk);
            }
            _ => v.extend((0..rng.next_u32() % 16).map(|_| rng.next_u32() as u8)),
        }
    }
    v
}

fn run(target: fn(&[u8]), seeds: &[Vec<u8>], iterations: usize, stream: u64) {
    let mut rng = Rng::for_stream(2026, stream);
    for s in seeds {
        target(s);
    }
    for k in 0..iterations {
        let input = mutate(&seeds[k % seeds.len()], &mut rng);
        target(&input);
    }
}

#[test]
fn manifest_parse_never_panics() {
    let seeds: Vec<Vec<u8>> =
        ["two-mirrors", "mirror-45", "box-door"].iter().map(|n| std::fs::read(common::manifest(n)).unwrap()).collect();
    run(mirrorvis::fuzzing::manifest_parse, &seeds, 300, 1);
}

#[test]
fn obj_load_never_panics() {
    let seeds = vec![
        common::QUAD_OBJ.as_bytes().to_vec(),
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\nf -1 -2 -3\n".to_vec(),
    ];
    run(mirrorvis::fuzzing::obj_load, &seeds, 2000, 2);
}

#[test]
fn database_decode_never_panics() {
    use mirrorvis::bake::{bake_with, SourceChoice};
    use mirrorvis::pvs::{BakeParams, Preset};
    let w = common::world("two-mirrors");
    let mut p = BakeParams::for_scene(Preset::Fast, &w.scene);
    p.cells = [1, 1, 1];
    p.mirror_grid = 2;
    p.patch_grid = 1;
    let (db, _) = bake_with(&w, &p, SourceChoice::Ray, false).unwrap();
    run(mirrorvis::fuzzing::database_decode, &[db.encode()], 2000, 3);
}

#[test]
fn database_structured_never_panics() {
    // Random inputs are the point here: every one builds a well-formed database.
    let mut rng = Rng::for_stream(11, 5);
    let seeds: Vec<Vec<u8>> = (0..16).map(|_| (0..4096).map(|_| rng.next_u32() as u8).collect()).collect();
    run(mirrorvis::fuzzing::database_structured, &seeds, 400, 5);
    // The all-zero input (an exhausted fuzzer input) is a case too.
    mirrorvis::fuzzing::database_structured(&[]);
}

#[test]
fn beam_patch_math_never_panics() {
    let mut rng = Rng::for_stream(7, 4);
    let seeds: Vec<Vec<u8>> = (0..8).map(|_| (0..160).map(|_| rng.next_u32() as u8).collect()).collect();
    run(mirrorvis::fuzzing::beam_patch_math, &seeds, 20_000, 4);
}

#[test]
fn tolerances_parse_never_panics() {
    let seeds: Vec<Vec<u8>> = ["two-mirrors", "paper-hall", "kitchen"]
        .iter()
        .map(|n| std::fs::read(common::manifest(n).with_file_name("tolerances.toml")).unwrap())
        .collect();
    run(mirrorvis::fuzzing::tolerances_parse, &seeds, 1000, 6);
}

#[test]
fn snapshot_spec_parse_never_panics() {
    let seeds = vec![
        std::fs::read(common::manifest("paper-hall").with_file_name("snapshots.toml")).unwrap(),
        b"[[cases]]\nview = \"front\"\nmode = \"trace\"\nsize = [8, 6]\ndepth = 1\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n".to_vec(),
    ];
    run(mirrorvis::fuzzing::snapshot_spec_parse, &seeds, 1000, 7);
}

#[test]
fn stats_json_camera_never_panics() {
    let seeds = vec![
        br#"{"camera": {"eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "vfov_deg": 60.0, "width": 64, "height": 48, "near": 0.001}}"#.to_vec(),
        br#"{"camera": {"eye": [1e30, 0.0, 4.0], "target": [0.0, 0.0, 4.0], "up": [0.0, 0.0, 0.0], "vfov_deg": 179.5, "width": 64, "height": 48, "near": -1}}"#.to_vec(),
    ];
    run(mirrorvis::fuzzing::stats_json_camera, &seeds, 2000, 8);
}
