//! Bad files: OBJ geometry, PVS databases (also ones whose checksums are right but whose
//! contents are not: re-encoded after editing), frame folders for `compare`, and output paths
//! that name one of the command's own inputs.

use std::path::Path;
use std::sync::OnceLock;

use mirrorvis::pvs::database::FORMAT_VERSION;
use mirrorvis::pvs::{PvsDatabase, SetIds};

use super::harness::{scene_text, Case};

pub const OBJ_SCENE: &str = "name = \"o\"\n[geometry]\nobj = \"m.obj\"\n";
pub const QUAD: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nusemtl red\nf 1 2 3 4\n";
pub const MTL: &str = "newmtl red\nKd 0.8 0.1 0.1\n";

fn obj(name: &str, obj: &str, expect: &[&str]) -> Case {
    Case::new(name, "scene {d}/scene.toml", expect).file("scene.toml", OBJ_SCENE).file("m.obj", obj)
}

pub fn obj_cases() -> Vec<Case> {
    vec![
        obj("empty", "", &["m.obj", "no faces"]),
        obj("only-vertices", "v 0 0 0\nv 1 0 0\n", &["m.obj", "no faces"]),
        obj("index-out-of-range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", &["m.obj"]),
        obj("index-zero", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", &["m.obj"]),
        obj("negative-index-out-of-range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -9 -1 -2\n", &["m.obj"]),
        obj("two-vertex-face", "v 0 0 0\nv 1 0 0\nf 1 2\n", &["m.obj"]),
        obj("nan-vertex", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &["m.obj", "non-finite"]),
        obj("inf-vertex", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &["m.obj", "non-finite"]),
        obj("overflowing-vertex", "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &["m.obj", "non-finite"]),
        obj("garbage-face", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf a b c\n", &["m.obj"]),
        obj("short-vertex", "v 1 2\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &["m.obj"]),
        obj("texcoord-out-of-range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/9 2/9 3/9\n", &["m.obj"]),
        obj(
            "texcoord-negative-index-before-the-first",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/-3 3/1\n",
            &["m.obj", "line 5", "texture-coordinate index -3"],
        ),
        obj(
            "normal-index-near-usize-max",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//9223372036854775807 2//1 3//1\n",
            &["m.obj", "line 5", "normal index"],
        ),
        obj("missing-mtl", QUAD, &["m.mtl"]),
        obj("mtl-kd-nan", QUAD, &["red", "albedo"]).file("m.mtl", "newmtl red\nKd nan 0.1 0.1\n"),
        obj("mtl-kd-negative", QUAD, &["red", "albedo"]).file("m.mtl", "newmtl red\nKd -1 0.1 0.1\n"),
        obj("mtl-kd-one-value", QUAD, &["m.mtl", "line 2", "`Kd` has 1 value"]).file("m.mtl", "newmtl red\nKd 0.5\n"),
        obj("binary-garbage", "\u{0}\u{1}\u{2}\u{ff}f 1 2 3\n", &["m.obj"]),
        Case::new("obj-missing", "scene {d}/scene.toml", &["m.obj"]).file("scene.toml", OBJ_SCENE),
        Case::new("obj-is-a-folder", "scene {d}/scene.toml", &["m.obj"])
            .file("scene.toml", OBJ_SCENE)
            .setup(|d| std::fs::create_dir(d.join("m.obj")).unwrap()),
    ]
}

/// A small database of the two-mirrors scene, baked once in-process (rays: no GPU needed).
pub fn baked() -> &'static PvsDatabase {
    &baked_with_report().0
}

/// [`baked`] and the report of its bake.
pub fn baked_with_report() -> &'static (PvsDatabase, mirrorvis::bake::BakeReport) {
    static DB: OnceLock<(PvsDatabase, mirrorvis::bake::BakeReport)> = OnceLock::new();
    DB.get_or_init(|| {
        use mirrorvis::bake::{bake_with, SourceChoice};
        use mirrorvis::pvs::{BakeParams, Preset};
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("scene.toml");
        std::fs::write(&m, scene_text("two-mirrors")).unwrap();
        let opts = mirrorvis::PrepareOptions { cache_dir: None, ..Default::default() };
        let w = mirrorvis::World::load(&m, &opts).unwrap();
        let mut p = BakeParams::for_scene(Preset::Fast, &w.scene);
        p.cells = [1, 1, 2];
        p.mirror_grid = 2;
        p.patch_grid = 1;
        let (db, report) = bake_with(&w, &p, SourceChoice::Ray, false).unwrap();
        assert!(db.mirrors.iter().any(|m| m.baked), "the fixture must have map G");
        (db, report)
    })
}

/// The baked database edited, then encoded again: the checksums are right, the content is not.
fn edited(f: impl FnOnce(&mut PvsDatabase)) -> Vec<u8> {
    let mut db = baked().clone();
    f(&mut db);
    db.encode()
}

/// [`baked`] in draw clusters, as `bake` writes it, edited, then encoded again.
fn clustered(f: impl FnOnce(&mut PvsDatabase)) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("scene.toml");
    std::fs::write(&m, scene_text("two-mirrors")).unwrap();
    let scene = mirrorvis::scene::load_scene(&m).unwrap();
    let mut db = baked().clone().in_clusters(&scene);
    f(&mut db);
    db.encode()
}

/// The sections of an encoded database: (tag, payload).
fn sections(bytes: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
    let mut out = Vec::new();
    let mut at = 12;
    while at < bytes.len() {
        let tag: [u8; 4] = bytes[at..at + 4].try_into().unwrap();
        let len = u64::from_le_bytes(bytes[at + 4..at + 12].try_into().unwrap()) as usize;
        out.push((tag, bytes[at + 12..at + 12 + len].to_vec()));
        at += 12 + len + 16;
    }
    out
}

/// Rebuilds a database from sections, with fresh checksums.
fn assemble(version: u32, sections: &[([u8; 4], Vec<u8>)]) -> Vec<u8> {
    let mut out = b"MIRRORVS".to_vec();
    out.extend_from_slice(&version.to_le_bytes());
    for (tag, payload) in sections {
        out.extend_from_slice(tag);
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(payload);
        out.extend_from_slice(&xxhash_rust::xxh3::xxh3_128(payload).to_le_bytes());
    }
    out
}

/// One section's payload replaced (checksums recomputed).
fn with_section(tag: &[u8; 4], f: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut s = sections(&baked().encode());
    f(&mut s.iter_mut().find(|(t, _)| t == tag).unwrap().1);
    assemble(FORMAT_VERSION, &s)
}

/// The header's JSON edited as a value (checksums recomputed).
fn with_header(f: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    with_section(b"HEAD", |p| {
        let mut v: serde_json::Value = serde_json::from_slice(p).unwrap();
        f(&mut v);
        *p = serde_json::to_vec(&v).unwrap();
    })
}

/// `inspect --manifest` on the database; `render --mode overlay` for the ones marked so.
fn db(name: &str, bytes: Vec<u8>, expect: &[&str]) -> Case {
    let mut e = vec!["db.pvs"];
    e.extend_from_slice(expect);
    Case::new(name, "inspect {d}/db.pvs --manifest {d}/scene.toml", &e)
        .file("scene.toml", scene_text("two-mirrors"))
        .file("db.pvs", bytes)
}

fn db_with(cmd: &str, name: &str, bytes: Vec<u8>, expect: &[&str]) -> Case {
    let mut c = db(name, bytes, expect);
    c.args = format!("{cmd} --pvs {{d}}/db.pvs {{d}}/scene.toml").split_whitespace().map(str::to_string).collect();
    c
}

fn set(ids: &[u32]) -> roaring::RoaringBitmap {
    ids.iter().copied().collect()
}

pub fn database_cases() -> Vec<Case> {
    let good = baked().encode();
    let n = good.len();
    let huge = u32::MAX - 1;
    let out_of_range_f = || edited(|d| d.cells[0].patches[0] = set(&[huge]));
    vec![
        db("empty", Vec::new(), &["truncated"]),
        db("wrong-magic", [b"NOTAPVS!".as_slice(), &good[8..]].concat(), &["magic"]),
        db("future-version", assemble(FORMAT_VERSION + 1, &sections(&good)), &["version"]),
        db("truncated-half", good[..n / 2].to_vec(), &["truncated"]),
        db("truncated-last-byte", good[..n - 1].to_vec(), &["truncated"]),
        db(
            "flipped-byte",
            {
                let mut b = good.clone();
                b[n / 2] ^= 0x40;
                b
            },
            &[],
        ),
        db("trailing-bytes", [good.as_slice(), b"xx"].concat(), &["trailing"]),
        db("section-missing", assemble(FORMAT_VERSION, &sections(&good)[..3]), &["GMAP"]),
        db(
            "sections-swapped",
            {
                let mut s = sections(&good);
                s.swap(1, 2);
                assemble(FORMAT_VERSION, &s)
            },
            &["FMAP"],
        ),
        db("header-not-json", with_section(b"HEAD", |p| *p = b"{not json".to_vec()), &["HEAD"]),
        db("header-params-invalid", with_header(|h| h["params"]["face_grid"] = 0.into()), &["HEAD", "face_grid"]),
        db(
            "header-cells-u32-max",
            with_header(|h| h["params"]["cells"] = serde_json::json!([4294967295u32, 1, 1])),
            &["HEAD", "cells"],
        ),
        db("header-region-nan", with_header(|h| h["region"]["min"][0] = serde_json::Value::Null), &["HEAD"]),
        db("header-region-other", with_header(|h| h["region"]["min"][0] = (-5.0).into()), &["view region"]),
        db("header-stale-hash", with_header(|h| h["scene_hash"] = "0123".into()), &["stale"]),
        db("header-renders-not-a-number", with_header(|h| h["renders"] = "many".into()), &["HEAD"]),
        db("fmap-cell-count", with_section(b"FMAP", |p| p[0..4].copy_from_slice(&7u32.to_le_bytes())), &["FMAP"]),
        db(
            "gmap-mirror-count-u32-max",
            with_section(b"GMAP", |p| p[0..4].copy_from_slice(&u32::MAX.to_le_bytes())),
            &["GMAP"],
        ),
        db(
            "set-runs-garbage",
            with_section(b"FMAP", |p| {
                let k = 4 + 8 + 4 + 4;
                for b in &mut p[k..k + 8] {
                    *b = 0xff;
                }
            }),
            &["FMAP"],
        ),
        db("f-id-out-of-range", out_of_range_f(), &["FMAP", "outside"]),
        db("f-id-zero", edited(|d| d.cells[1].patches[2] = set(&[0, 3])), &["FMAP", "outside"]),
        db("beam-code-out-of-range", edited(|d| d.cells[0].beams[0] = set(&[huge])), &["BEAM", "outside"]),
        db("beam-lists-for-too-few-patches", edited(|d| d.cells[0].beams.truncate(2)), &["BEAM"]),
        db(
            "g-id-out-of-range",
            edited(|d| {
                let m = d.mirrors.iter_mut().find(|m| m.baked).unwrap();
                m.sets[0] = set(&[huge]);
            }),
            &["GMAP", "outside"],
        ),
        db(
            "g-too-few-sets",
            edited(|d| {
                let m = d.mirrors.iter_mut().find(|m| m.baked).unwrap();
                m.sets.pop();
            }),
            &["GMAP"],
        ),
        db(
            "g-mirror-missing",
            edited(|d| {
                d.mirrors.pop();
            }),
            &["GMAP", "mirrors"],
        ),
        db(
            "g-unbaked-with-sets",
            edited(|d| {
                let m = d.mirrors.iter_mut().find(|m| m.baked).unwrap();
                m.baked = false;
            }),
            &["GMAP"],
        ),
        db(
            "cell-unsampled-with-sets",
            edited(|d| {
                d.cells[0].samples = 0;
                d.cells[0].patches[0] = set(&[3]);
            }),
            &["FMAP"],
        ),
        db(
            "cell-renders-without-samples",
            edited(|d| {
                d.cells[0].samples = 0;
                d.cells[0].patches.iter_mut().for_each(|p| p.clear());
                d.cells[0].renders = 5;
            }),
            &["FMAP"],
        ),
        db("samples-above-max", edited(|d| d.cells[0].samples = u32::MAX), &["FMAP", "samples"]),
        // Sets in draw clusters: a table this build does not cut, ids past it, runs that ask for
        // more ids than a file may hold or touch each other.
        db(
            "clusters-of-another-count",
            clustered(|d| {
                if let SetIds::Clusters { clusters, .. } = &mut d.header.ids {
                    *clusters += 1;
                }
            }),
            &["HEAD", "clusters", "re-bake"],
        ),
        db(
            "clusters-of-another-size",
            clustered(|d| {
                if let SetIds::Clusters { triangles, .. } = &mut d.header.ids {
                    *triangles /= 2;
                }
            }),
            &["HEAD", "triangles", "re-bake"],
        ),
        db(
            "cluster-id-past-the-table",
            clustered(|d| {
                let SetIds::Clusters { clusters, .. } = d.header.ids else { unreachable!() };
                d.cells[0].patches[0] = set(&[clusters]);
            }),
            &["FMAP", "outside"],
        ),
        db(
            "g-cluster-id-past-the-table",
            clustered(|d| {
                let SetIds::Clusters { clusters, .. } = d.header.ids else { unreachable!() };
                d.mirrors.iter_mut().find(|m| m.baked).unwrap().sets[1] = set(&[clusters + 7]);
            }),
            &["GMAP", "outside"],
        ),
        db(
            "set-run-of-four-billion-ids",
            // Cell count, samples, renders and set count kept; the first set one run of 2^32 - 1.
            with_section(b"FMAP", |p| {
                p.truncate(16);
                p.extend_from_slice(&[1, 0, 0xfe, 0xff, 0xff, 0xff, 0x0f]);
                p.resize(p.len() + 4096, 0); // the other sets, empty
            }),
            &["FMAP", "cell 0", "set 0", "more than"],
        ),
        db(
            "set-runs-touching",
            with_section(b"FMAP", |p| {
                p.truncate(16);
                p.extend_from_slice(&[2, 0, 0, 0, 0]);
                p.resize(p.len() + 4096, 0); // the other sets, empty
            }),
            &["FMAP", "set 0", "touches"],
        ),
        db(
            "set-run-past-u32",
            with_section(b"FMAP", |p| {
                p.truncate(16);
                p.extend_from_slice(&[2, 0, 0, 0xfe, 0xff, 0xff, 0xff, 0x0f, 3]);
                p.resize(p.len() + 4096, 0); // the other sets, empty
            }),
            &["FMAP", "set 0", "past 2^32"],
        ),
        db(
            "another-scene",
            {
                let mut b = Vec::new();
                b.extend_from_slice(&good);
                b
            },
            &["stale"],
        )
        .file("scene.toml", scene_text("box-door")),
        db("is-a-folder", Vec::new(), &["db.pvs"]).setup(|d| {
            std::fs::remove_file(d.join("db.pvs")).unwrap();
            std::fs::create_dir(d.join("db.pvs")).unwrap()
        }),
        db_with(
            "render --view oblique --size 16x12 --mode overlay --out {d}/o",
            "render-overlay-out-of-range",
            out_of_range_f(),
            &["FMAP", "outside"],
        ),
        db_with(
            "render --view oblique --size 16x12 --mode overlay --out {d}/o",
            "render-overlay-beam-out-of-range",
            edited(|d| d.cells[1].beams[3] = set(&[huge])),
            &["BEAM"],
        ),
        db_with("walk --path down --size 8x8 --out {d}/w", "walk-out-of-range", out_of_range_f(), &["FMAP"]),
        db_with("table1 --size 8x8 --repeats 1", "table1-out-of-range", out_of_range_f(), &["FMAP"]),
        db_with(
            "verify --size 8x8 --views 0 --set-samples 1 --rays-per-beam 8 --repeats 1",
            "verify-out-of-range",
            out_of_range_f(),
            &["FMAP"],
        ),
    ]
}

pub fn frame(w: u32, h: u32, layers: usize) -> mirrorvis::tracer::Frame {
    let n = (w * h) as usize;
    mirrorvis::tracer::Frame {
        width: w,
        height: h,
        color: vec![glam::Vec3::splat(0.5); n],
        ids: (0..layers).map(|k| (0..n as u32).map(|i| i % 5 + k as u32).collect()).collect(),
    }
}

/// The files of a frame folder written by the library, as (name, bytes).
pub fn frame_files(dir: &str, f: &mirrorvis::tracer::Frame) -> Vec<(String, Vec<u8>)> {
    let t = tempfile::tempdir().unwrap();
    mirrorvis::output::write_frame(t.path(), f).unwrap();
    ["color.exr", "ids.exr", "color.png"]
        .iter()
        .map(|n| (format!("{dir}/{n}"), std::fs::read(t.path().join(n)).unwrap()))
        .collect()
}

/// `exr` with its data window's maximum corner moved to (2^17, 2^17): a header that claims a
/// 1.7e10-pixel image (over 100 GB of samples) in a few hundred bytes, within the format's
/// own coordinate limits.
fn huge_data_window(mut exr: Vec<u8>) -> Vec<u8> {
    let key = b"dataWindow\0box2i\0";
    let at = exr.windows(key.len()).position(|w| w == key).expect("an EXR names its data window") + key.len();
    // The attribute's size (i32 16), then xMin, yMin, xMax, yMax.
    for k in [2, 3] {
        exr[at + 4 + 4 * k..at + 8 + 4 * k].copy_from_slice(&(1i32 << 17).to_le_bytes());
    }
    exr
}

fn compare(name: &str, args: &str, r: Vec<(String, Vec<u8>)>, t: Vec<(String, Vec<u8>)>, expect: &[&str]) -> Case {
    let mut c = Case::new(name, &format!("compare {{d}}/r {{d}}/t {args}"), expect);
    c.files.extend(r);
    c.files.extend(t);
    c
}

fn replaced(mut files: Vec<(String, Vec<u8>)>, name: &str, bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    files.iter_mut().find(|(n, _)| n.ends_with(name)).unwrap().1 = bytes.to_vec();
    files
}

pub fn frame_cases() -> Vec<Case> {
    let r = || frame_files("r", &frame(8, 6, 2));
    let t = || frame_files("t", &frame(8, 6, 2));
    let colour_as_ids = frame_files("x", &frame(8, 6, 1)).remove(0).1;
    let other_size = frame_files("t", &frame(4, 4, 2));
    vec![
        compare("reference-missing", "", Vec::new(), t(), &["{d}/r"]),
        compare("test-missing", "", r(), Vec::new(), &["{d}/t"]),
        compare(
            "color-exr-missing",
            "",
            r(),
            t().into_iter().filter(|(n, _)| !n.ends_with("color.exr")).collect(),
            &["color.exr"],
        ),
        compare(
            "ids-exr-missing",
            "",
            r(),
            t().into_iter().filter(|(n, _)| !n.ends_with("ids.exr")).collect(),
            &["ids.exr"],
        ),
        compare("color-exr-garbage", "", replaced(r(), "color.exr", b"not an exr"), t(), &["color.exr"]),
        compare("ids-exr-garbage", "", r(), replaced(t(), "ids.exr", b"\x76\x2f\x31\x01garbage"), &["ids.exr"]),
        compare("ids-exr-empty", "", r(), replaced(t(), "ids.exr", b""), &["ids.exr"]),
        compare(
            "ids-exr-claims-a-huge-image",
            "",
            r(),
            replaced(t(), "ids.exr", &huge_data_window(t()[1].1.clone())),
            &["ids.exr", "data window", "too large"],
        ),
        compare(
            "color-exr-claims-a-huge-image",
            "",
            replaced(r(), "color.exr", &huge_data_window(r()[0].1.clone())),
            t(),
            &["color.exr", "data window", "too large"],
        ),
        compare("ids-exr-holds-colour", "", r(), replaced(t(), "ids.exr", &colour_as_ids), &["ids.exr"]),
        compare(
            "ids-and-colour-sizes-differ",
            "",
            r(),
            replaced(t(), "ids.exr", &other_size[1].1),
            &["ids.exr", "size"],
        ),
        compare("frames-of-different-sizes", "", r(), other_size.clone(), &["size"]),
        compare("json-onto-reference-colour", "--json {d}/r/color.exr", r(), t(), &["--json"]),
        compare("json-onto-test-ids", "--json {d}/t/ids.exr", r(), t(), &["--json"]),
        compare("diff-onto-a-file", "--diff {d}/r/color.png", r(), t(), &["color.png"]),
        compare("test-is-a-file", "", r(), vec![("t".to_string(), b"x".to_vec())], &["{d}/t"]),
    ]
}

pub fn link(d: &Path, from: &str, to: &str, hard: bool) {
    if hard {
        std::fs::hard_link(d.join(to), d.join(from)).unwrap();
    } else {
        std::os::unix::fs::symlink(d.join(to), d.join(from)).unwrap();
    }
}

pub fn output_cases() -> Vec<Case> {
    let m45 = || scene_text("mirror-45");
    let bake = "bake --preset fast --source ray --cells 1x1x1";
    let objs = |c: Case| c.file("scene.toml", OBJ_SCENE).file("m.obj", QUAD).file("m.mtl", MTL);
    let pvs = baked().encode();
    let two = || scene_text("two-mirrors");
    vec![
        Case::new(
            "bake-out-onto-manifest",
            &format!("{bake} --out {{d}}/scene.toml {{d}}/scene.toml"),
            &["--out", "scene.toml"],
        )
        .file("scene.toml", m45()),
        Case::new(
            "bake-out-onto-manifest-by-dotdot",
            &format!("{bake} --out {{d}}/sub/../scene.toml {{d}}/scene.toml"),
            &["--out"],
        )
        .file("scene.toml", m45())
        .file("sub/keep", ""),
        Case::new(
            "bake-out-onto-manifest-by-symlink",
            &format!("{bake} --out {{d}}/alias.pvs {{d}}/scene.toml"),
            &["--out"],
        )
        .file("scene.toml", m45())
        .setup(|d| link(d, "alias.pvs", "scene.toml", false)),
        Case::new(
            "bake-out-onto-manifest-by-hard-link",
            &format!("{bake} --out {{d}}/alias.pvs {{d}}/scene.toml"),
            &["--out"],
        )
        .file("scene.toml", m45())
        .setup(|d| link(d, "alias.pvs", "scene.toml", true)),
        Case::new("bake-sidecar-onto-manifest", &format!("{bake} --out {{d}}/db {{d}}/db.json"), &["--out", "db.json"])
            .file("db.json", m45()),
        objs(Case::new(
            "bake-out-onto-obj",
            &format!("{bake} --out {{d}}/m.obj {{d}}/scene.toml"),
            &["--out", "m.obj"],
        )),
        objs(Case::new(
            "bake-out-onto-mtl",
            &format!("{bake} --out {{d}}/m.mtl {{d}}/scene.toml"),
            &["--out", "m.mtl"],
        )),
        Case::new("bake-out-is-a-folder", &format!("{bake} --out {{d}}/sub {{d}}/scene.toml"), &["sub"])
            .file("scene.toml", m45())
            .file("sub/keep", "x"),
        objs(Case::new(
            "export-obj-onto-own-obj",
            "scene {d}/scene.toml --export-obj {d}/m.obj",
            &["--export-obj", "m.obj"],
        )),
        objs(Case::new(
            "export-obj-mtl-onto-own-mtl",
            "scene {d}/scene.toml --export-obj {d}/sub/../m.obj",
            &["--export-obj"],
        ))
        .file("sub/keep", ""),
        objs(Case::new(
            "export-obj-mtl-onto-manifest",
            "scene {d}/scene.mtl --export-obj {d}/scene.obj",
            &["--export-obj", "scene.mtl"],
        ))
        .file("scene.mtl", OBJ_SCENE),
        objs(Case::new(
            "export-obj-onto-manifest",
            "scene {d}/scene.toml --export-obj {d}/scene.toml",
            &["--export-obj", "scene.toml"],
        )),
        Case::new(
            "trace-stats-onto-manifest",
            "trace --view front --size 8x8 --out {d} {d}/stats.json",
            &["--out", "stats.json"],
        )
        .file("stats.json", m45()),
        Case::new(
            "trace-out-onto-manifest-file",
            "trace --view front --size 8x8 --out {d}/scene.toml {d}/scene.toml",
            &["scene.toml"],
        )
        .file("scene.toml", m45()),
        Case::new(
            "render-stats-onto-pvs",
            "render --view oblique --size 8x8 --mode overlay --pvs {d}/stats.json --out {d} {d}/scene.toml",
            &["--out", "stats.json"],
        )
        .file("scene.toml", two())
        .file("stats.json", pvs.clone()),
        Case::new(
            "walk-csv-onto-pvs",
            "walk --path down --size 8x8 --pvs {d}/stats.csv --out {d} {d}/scene.toml",
            &["--out", "stats.csv"],
        )
        .file("scene.toml", two())
        .file("stats.csv", pvs.clone()),
        Case::new(
            "table1-json-onto-pvs",
            "table1 --size 8x8 --repeats 1 --pvs {d}/table1.json --out {d} {d}/scene.toml",
            &["--out", "table1.json"],
        )
        .file("scene.toml", two())
        .file("table1.json", pvs.clone()),
        Case::new(
            "verify-json-onto-pvs",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --json {d}/db.pvs {d}/scene.toml",
            &["--json", "db.pvs"],
        )
        .file("scene.toml", two())
        .file("db.pvs", pvs.clone()),
        Case::new(
            "verify-json-onto-manifest",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --json {d}/scene.toml {d}/scene.toml",
            &["--json", "scene.toml"],
        )
        .file("scene.toml", two())
        .file("db.pvs", pvs.clone()),
        Case::new(
            "verify-report-onto-manifest",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --report {d} {d}/report.md",
            &["--report", "report.md"],
        )
        .file("report.md", two())
        .file("db.pvs", pvs.clone()),
        Case::new("sweep-json-onto-manifest", "sweep --json {d}/scene.toml {d}/scene.toml", &["--json", "scene.toml"])
            .file("scene.toml", two()),
        Case::new(
            "snapshot-json-onto-spec",
            "snapshot {d}/scene.toml --json {d}/snapshots.toml",
            &["--json", "snapshots.toml"],
        )
        .file("scene.toml", m45())
        .file("snapshots.toml", ""),
        Case::new(
            "demo-out-onto-manifest",
            "demo --preset fast --manifest {d}/report.md --out {d}",
            &["--out", "report.md"],
        )
        .file("report.md", m45()),
    ]
}

pub fn fifo(d: &Path, name: &str) {
    let status = std::process::Command::new("mkfifo").arg(d.join(name)).status().expect("mkfifo runs");
    assert!(status.success(), "mkfifo {name}");
}

/// Inputs that are not regular files: a FIFO blocks a reader forever, a device never ends, a
/// directory is a mistake. Each is refused, naming the file and what it is.
pub fn special_file_cases() -> Vec<Case> {
    let objs = |c: Case| c.file("scene.toml", OBJ_SCENE);
    vec![
        Case::new("manifest-is-a-fifo", "scene {d}/scene.toml", &["scene.toml", "FIFO"])
            .setup(|d| fifo(d, "scene.toml")),
        Case::new("manifest-is-a-folder", "scene {d}/sub", &["sub", "directory"]).file("sub/keep", "x"),
        Case::new("manifest-is-dev-zero", "scene /dev/zero", &["/dev/zero", "device"]),
        Case::new("database-is-a-fifo", "inspect {d}/db", &["db", "FIFO"]).setup(|d| fifo(d, "db")),
        Case::new("database-is-dev-urandom", "inspect /dev/urandom", &["/dev/urandom", "device"]),
        Case::new(
            "overlay-database-is-dev-zero",
            "render {d}/scene.toml --mode overlay --pvs /dev/zero --view down-the-corridor --out {d}/o",
            &["/dev/zero", "device"],
        )
        .file("scene.toml", scene_text("two-mirrors")),
        objs(Case::new("obj-is-a-fifo", "scene {d}/scene.toml", &["m.obj", "FIFO"])).setup(|d| fifo(d, "m.obj")),
        objs(Case::new("mtl-is-a-fifo", "scene {d}/scene.toml", &["m.mtl", "FIFO"]))
            .file("m.obj", QUAD)
            .setup(|d| fifo(d, "m.mtl")),
        objs(Case::new("obj-is-a-folder", "scene {d}/scene.toml", &["m.obj", "directory"])).file("m.obj/keep", "x"),
        Case::new("snapshot-spec-is-a-fifo", "snapshot {d}/scene.toml --spec {d}/spec.toml", &["spec.toml", "FIFO"])
            .file("scene.toml", scene_text("two-mirrors"))
            .setup(|d| fifo(d, "spec.toml")),
    ]
}
