//! Outputs never overwrite inputs: every subcommand lists what it reads and what it will
//! write, and [`check_outputs`] refuses, before any work, an output that is one of the inputs —
//! by file identity (device + inode: hard links, symlinks) and by canonical path (`a/../b`,
//! files that do not exist yet). `bake --out scene.toml` used to replace the manifest.
//!
//! What a command reads is listed by the helpers here, one per kind of input, so every
//! command that reads it lists the same files: [`scene_inputs`] (the manifest, its OBJ, the MTLs
//! by the names the OBJ loader opens, the `tolerances.toml` beside it), [`pvs_inputs`] (a
//! database and its `.json` report), [`frame_inputs`] (a frame folder's files, its `stats.json`
//! camera included), and folders of inputs (snapshot references), inside which nothing may be
//! written.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// What a command will write.
#[derive(Clone, Debug)]
pub enum Output {
    /// One file, named by the flag (library name) that chose it.
    File { field: &'static str, path: PathBuf },
    /// A report (`--json`): a file, or a stream where the user names one (`-`, a pipe).
    Report { field: &'static str, path: PathBuf },
    /// A folder of files the command names itself (frames, views): no input may lie in it.
    Folder { field: &'static str, path: PathBuf },
}

impl Output {
    pub fn file(field: &'static str, path: impl Into<PathBuf>) -> Output {
        Output::File { field, path: path.into() }
    }
    pub fn report(field: &'static str, path: impl Into<PathBuf>) -> Output {
        Output::Report { field, path: path.into() }
    }
    pub fn folder(field: &'static str, path: impl Into<PathBuf>) -> Output {
        Output::Folder { field, path: path.into() }
    }
    /// The files `names` inside the folder `dir` (a frame folder: color.exr, stats.json, …),
    /// and `dir` itself, which must not be an input file either.
    pub fn files_in(field: &'static str, dir: &Path, names: &[&str]) -> Vec<Output> {
        let mut v = vec![Output::file(field, dir)];
        v.extend(names.iter().map(|n| Output::file(field, dir.join(n))));
        v
    }
}

/// The canonical form of a path that may not exist yet: its nearest existing ancestor
/// canonicalized, the rest appended (without `..`, which `canonicalize` already resolved above).
fn canonical(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let abs = if p.is_absolute() { p.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(p) };
    let mut rest = Vec::new();
    let mut cur = abs.as_path();
    loop {
        if let Ok(c) = cur.canonicalize() {
            let mut out = c;
            for part in rest.iter().rev() {
                if *part == std::ffi::OsStr::new("..") {
                    out.pop();
                } else if *part != std::ffi::OsStr::new(".") {
                    out.push(part);
                }
            }
            return out;
        }
        match (cur.parent(), cur.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                cur = parent;
            }
            _ => return abs,
        }
    }
}

#[cfg(unix)]
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &Path, _: &Path) -> bool {
    false
}

/// Refuses any output that is (or, for a folder, contains) one of `inputs`, or lies inside an
/// input that is a folder.
pub fn check_outputs(inputs: &[PathBuf], outputs: &[Output]) -> Result<()> {
    let inputs: Vec<(&PathBuf, PathBuf, bool)> = inputs.iter().map(|i| (i, canonical(i), i.is_dir())).collect();
    for o in outputs {
        let (field, path, folder) = match o {
            Output::File { field, path } => (*field, path, false),
            Output::Report { field, path } => (*field, path, false),
            Output::Folder { field, path } => (*field, path, true),
        };
        // What the writer would refuse at the end (a device, a directory), refused now.
        let named = |e: Error| match e {
            Error::Io { path, source } => Error::Param { field, message: format!("{}: {source}", path.display()) },
            other => other,
        };
        match o {
            Output::File { .. } => crate::output::write::preflight(path, crate::output::write::Stream::Refused),
            Output::Report { .. } => crate::output::write::preflight(path, crate::output::write::Stream::Allowed),
            Output::Folder { .. } => Ok(()),
        }
        .map_err(named)?;
        let c = canonical(path);
        if path.as_os_str() == "-" {
            continue;
        }
        // Every input it clashes with is named (a folder may hold several).
        let mut clashes: Vec<String> = Vec::new();
        let mut what = "would overwrite";
        for (input, ci, input_folder) in &inputs {
            let inside = *input_folder && c.starts_with(ci);
            if same_file(path, input) || *ci == c || (folder && ci.starts_with(&c)) || inside {
                what = if inside {
                    "would write inside the input folder"
                } else if folder && *ci != c {
                    "would write into the folder holding"
                } else {
                    "would overwrite"
                };
                let name = input.display().to_string();
                if !clashes.contains(&name) {
                    clashes.push(name);
                }
            }
        }
        if !clashes.is_empty() {
            let s = if clashes.len() > 1 { "s" } else { "" };
            return Err(Error::Param {
                field,
                message: format!(
                    "{}: this output {what} the input{s} {}; choose another path",
                    path.display(),
                    clashes.join(", ")
                ),
            });
        }
    }
    Ok(())
}

/// The files a scene manifest reads: itself, its OBJ and the OBJ's MTL libraries (by the names
/// the loader opens them: a name with spaces is one name), and the `tolerances.toml` beside it
/// (`compare --scene`, `verify` and `snapshot` read it). A manifest that does not parse fails to
/// load later, by name.
pub fn scene_inputs(manifest: &Path) -> Vec<PathBuf> {
    let mut v = vec![manifest.to_path_buf(), crate::compare::tolerance::Tolerances::beside(manifest)];
    if let Ok(m) = crate::scene::manifest::Manifest::read(manifest) {
        if let Some(obj) = &m.geometry.obj {
            let obj = manifest.parent().unwrap_or(Path::new(".")).join(obj);
            v.extend(crate::scene::obj::mtl_paths(&obj));
            v.push(obj);
        }
    }
    v
}

/// A PVS database and the bake report beside it (`DB.json`, read by `verify` and the cache).
pub fn pvs_inputs(db: &Path) -> Vec<PathBuf> {
    vec![db.to_path_buf(), crate::bake::run::sidecar_path(db)]
}

/// The files of a frame folder a command reads: its images and its `stats.json` (the camera).
pub fn frame_inputs(dir: &Path) -> Vec<PathBuf> {
    ["color.exr", "ids.exr", "color.png", "stats.json"].iter().map(|n| dir.join(n)).collect()
}

/// What `compare` reads (both frame folders; with `--scene`, the scene and its tolerances),
/// and what it writes (`--json`, the `--diff` folder).
pub fn check_compare(
    reference: &Path,
    test: &Path,
    scene: Option<&Path>,
    json: Option<&Path>,
    diff: Option<&Path>,
) -> Result<()> {
    let mut inputs: Vec<PathBuf> = [reference, test].iter().flat_map(|d| frame_inputs(d)).collect();
    inputs.extend(scene.map(scene_inputs).unwrap_or_default());
    let mut outputs: Vec<Output> = json.map(|j| Output::report("json", j)).into_iter().collect();
    outputs.extend(diff.map(|d| Output::folder("diff", d)));
    check_outputs(&inputs, &outputs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_the_same_file_by_any_name() {
        let d = tempfile::tempdir().unwrap();
        let m = d.path().join("scene.toml");
        std::fs::write(&m, "x").unwrap();
        std::fs::create_dir(d.path().join("sub")).unwrap();
        let ins = [m.clone()];
        assert!(check_outputs(&ins, &[Output::file("out", d.path().join("db.pvs"))]).is_ok());
        for p in [m.clone(), d.path().join("sub/../scene.toml"), d.path().join("./scene.toml")] {
            let e = check_outputs(&ins, &[Output::file("out", &p)]).unwrap_err().to_string();
            assert!(e.starts_with("out: ") && e.contains("scene.toml"), "{e}");
        }
        assert!(check_outputs(&ins, &[Output::folder("out", d.path())]).is_err());
        std::fs::hard_link(&m, d.path().join("alias")).unwrap();
        assert!(check_outputs(&ins, &[Output::file("out", d.path().join("alias"))]).is_err());
    }
}
