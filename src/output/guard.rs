//! Outputs never overwrite inputs: every subcommand lists what it reads and what it will
//! write, and [`check_outputs`] refuses, before any work, an output that is one of the inputs —
//! by file identity (device + inode: hard links, symlinks) and by canonical path (`a/../b`,
//! files that do not exist yet). `bake --out scene.toml` used to replace the manifest.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// What a command will write.
#[derive(Clone, Debug)]
pub enum Output {
    /// One file, named by the flag (library name) that chose it.
    File { field: &'static str, path: PathBuf },
    /// A folder of files the command names itself (frames, views): no input may lie in it.
    Folder { field: &'static str, path: PathBuf },
}

impl Output {
    pub fn file(field: &'static str, path: impl Into<PathBuf>) -> Output {
        Output::File { field, path: path.into() }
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

/// Refuses any output that is (or, for a folder, contains) one of `inputs`.
pub fn check_outputs(inputs: &[PathBuf], outputs: &[Output]) -> Result<()> {
    let inputs: Vec<(&PathBuf, PathBuf)> = inputs.iter().map(|i| (i, canonical(i))).collect();
    for o in outputs {
        let (field, path, folder) = match o {
            Output::File { field, path } => (*field, path, false),
            Output::Folder { field, path } => (*field, path, true),
        };
        let c = canonical(path);
        for (input, ci) in &inputs {
            let clash = same_file(path, input) || *ci == c || (folder && ci.starts_with(&c));
            if clash {
                let what = if folder { "would write into the folder holding" } else { "would overwrite" };
                return Err(Error::Param {
                    field,
                    message: format!(
                        "{}: this output {what} the input {}; choose another path",
                        path.display(),
                        input.display()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The files a scene manifest reads: itself, its OBJ and the OBJ's MTL libraries (as far as
/// they can be found; a manifest that does not parse fails to load later, by name).
pub fn scene_inputs(manifest: &Path) -> Vec<PathBuf> {
    let mut v = vec![manifest.to_path_buf()];
    if let Ok(m) = crate::scene::manifest::Manifest::read(manifest) {
        if let Some(obj) = &m.geometry.obj {
            let obj = manifest.parent().unwrap_or(Path::new(".")).join(obj);
            v.extend(crate::scene::obj::mtl_paths(&obj));
            v.push(obj);
        }
    }
    v
}

/// The four files `compare` reads, and the files it writes (`--json`, `--diff`'s images).
pub fn check_compare(reference: &Path, test: &Path, json: Option<&Path>, diff: Option<&Path>) -> Result<()> {
    let inputs: Vec<PathBuf> =
        [reference, test].iter().flat_map(|d| [d.join("color.exr"), d.join("ids.exr")]).collect();
    let mut outputs: Vec<Output> = json.map(|j| Output::file("json", j)).into_iter().collect();
    if let Some(d) = diff {
        outputs.push(Output::file("diff", d.join("difference.png")));
        outputs.extend((0..16).map(|k| Output::file("diff", d.join(format!("ids-difference-layer{k}.png")))));
    }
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
