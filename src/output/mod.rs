//! Frame files, written atomically: `color.exr` (linear RGB), `color.png` (sRGB), `ids.exr`
//! (one u32 channel per ID layer: `layer0`, `layer1`, …) and `stats.json`; and reading them back.

pub mod guard;
pub mod sheet;
pub mod write;

use std::path::Path;

use exr::prelude::*;
use glam::Vec3;

use crate::error::{Error, Result};
use crate::tracer::Frame;
use crate::util::{write_atomic, write_atomic_with};

/// sRGB transfer function of a linear value, clamped to [0, 1].
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The frame's colour as 8-bit sRGB, row-major RGB.
pub fn srgb8(frame: &Frame) -> Vec<u8> {
    frame.color.iter().flat_map(|c| c.to_array().map(|v| (linear_to_srgb(v) * 255.0 + 0.5) as u8)).collect()
}

pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    let mut bytes = Vec::new();
    {
        use image::ImageEncoder;
        let enc = image::codecs::png::PngEncoder::new(&mut bytes);
        enc.write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
            .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?;
    }
    write_atomic(path, &bytes)
}

fn exr_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image { path: path.to_path_buf(), message: e.to_string() }
}

// Both EXR writers compress in file order (`non_parallel`): the parallel writer stores chunks in
// the order its threads finish them, so the same frame gave different bytes from run to run.
pub fn write_color_exr(path: &Path, frame: &Frame) -> Result<()> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let channel =
        |name: &str, k: usize| AnyChannel::new(name, FlatSamples::F32(frame.color.iter().map(|c| c[k]).collect()));
    let channels = AnyChannels::sort(vec![channel("R", 0), channel("G", 1), channel("B", 2)].into_iter().collect());
    let image = Image::from_channels((w, h), channels);
    write_atomic_with(path, |file| {
        image.write().non_parallel().to_buffered(std::io::BufWriter::new(file)).map_err(std::io::Error::other)
    })
}

pub fn write_ids_exr(path: &Path, frame: &Frame) -> Result<()> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let channels = frame
        .ids
        .iter()
        .enumerate()
        .map(|(k, ids)| AnyChannel::new(format!("layer{k}").as_str(), FlatSamples::U32(ids.clone())))
        .collect();
    let image = Image::from_channels((w, h), AnyChannels::sort(channels));
    write_atomic_with(path, |file| {
        image.write().non_parallel().to_buffered(std::io::BufWriter::new(file)).map_err(std::io::Error::other)
    })
}

/// The files of a frame folder (`trace`, `render`): the images and `stats.json`.
pub const FRAME_FILES: &[&str] = &["color.exr", "color.png", "ids.exr", "stats.json"];

/// Replaces the frame folder `dir` as one unit ([`write::FolderUnit`]): the frame's images, and
/// whatever `more` writes into the new folder (stats, difference images), swapped in together.
pub fn replace_frame(
    field: &'static str,
    dir: &Path,
    owned: &[&str],
    frame: &Frame,
    more: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let unit = write::FolderUnit::begin(field, dir, owned)?;
    write_frame(unit.path(), frame)?;
    more(unit.path())?;
    unit.commit()
}

/// Writes the frame's image files into `dir` (created if needed). Commands replace a frame
/// folder through [`replace_frame`] or a [`write::FolderUnit`], which call this on the new folder.
pub fn write_frame(dir: &Path, frame: &Frame) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_color_exr(&dir.join("color.exr"), frame)?;
    write_png_rgb8(&dir.join("color.png"), frame.width, frame.height, &srgb8(frame))?;
    write_ids_exr(&dir.join("ids.exr"), frame)
}

/// What every frame's `stats.json` starts with: which tool, scene and camera made it.
#[derive(serde::Serialize)]
pub struct FrameHeader<'a> {
    pub tool: &'static str,
    pub version: &'static str,
    pub scene: &'a str,
    pub content_hash: &'a str,
    pub view: &'a str,
    pub camera: &'a crate::geometry::Camera,
}

impl<'a> FrameHeader<'a> {
    pub fn new(
        tool: &'static str,
        scene: &'a crate::scene::Scene,
        view: &'a str,
        camera: &'a crate::geometry::Camera,
    ) -> Self {
        FrameHeader {
            tool,
            version: env!("CARGO_PKG_VERSION"),
            scene: &scene.name,
            content_hash: scene.content_hash(),
            view,
            camera,
        }
    }
}

/// A JSON file that must be a file (a frame's `stats.json`, a sidecar, a table): replaced
/// atomically, never written into a device or pipe ([`write::write_regular`]).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    write_atomic(path, json_text(path, value)?.as_bytes())
}

/// A `--json` report: a file replaced atomically, or a stream where the user names one (`-` for
/// stdout, a pipe, `/dev/stdout`) — [`write::Stream::Allowed`].
pub fn write_json_report(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = json_text(path, value)?;
    write::write_file(path, write::Stream::Allowed, |w| std::io::Write::write_all(w, text.as_bytes()))
}

fn json_text(path: &Path, value: &impl serde::Serialize) -> Result<String> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Image { path: path.to_path_buf(), message: format!("encoding JSON: {e}") })?;
    Ok(text + "\n")
}

/// The camera a frame folder's `stats.json` (`text`, read from `path`) records, validated like
/// a camera given on the command line (finite, target ≠ eye, up not parallel, vfov and near in
/// range) and of the frames' own size `frame`: a camera that cannot have made the frames would
/// classify every mismatch against the wrong rays. Errors name the file and `camera`.
pub fn parse_recorded_camera(text: &str, path: &Path, frame: (u32, u32)) -> Result<crate::geometry::Camera> {
    let bad = |message: String| Error::Manifest { path: path.to_path_buf(), message };
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let camera: crate::geometry::Camera =
        serde_json::from_value(v["camera"].clone()).map_err(|e| bad(format!("camera: not a usable camera ({e})")))?;
    camera.validate().map_err(|e| bad(format!("camera: {e}")))?;
    if (camera.width, camera.height) != frame {
        return Err(bad(format!(
            "camera: its image size {}x{} is not the frames' {}x{}",
            camera.width, camera.height, frame.0, frame.1
        )));
    }
    Ok(camera)
}

/// Width, height and the named channels of an EXR file.
type Channels = (usize, usize, Vec<(String, FlatSamples)>);

fn read_channels(dir: &std::fs::File, dir_path: &Path, name: &str) -> Result<Channels> {
    // Read once through the checked reader, relative to the opened folder, then decoded from
    // memory: the file checked is the file decoded, and both files of a frame come from the
    // same folder.
    let path = &dir_path.join(name);
    let bytes = crate::util::read_input_in(dir, dir_path, name)?;
    check_exr_header(path, &bytes)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(&bytes))
        .map_err(|e| exr_err(path, e))?;
    let size = image.layer_data.size;
    let chans = image.layer_data.channel_data.list.into_iter().map(|c| (c.name.to_string(), c.sample_data)).collect();
    Ok((size.0, size.1, chans))
}

/// Refuses an EXR whose header asks for more memory than the budget before any pixel is read:
/// a few bytes of header can claim a 2^31 × 2^31 data window, which the decoder would try to
/// allocate (an abort, not an error).
fn check_exr_header(path: &Path, bytes: &[u8]) -> Result<()> {
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).map_err(|e| exr_err(path, e))?;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
        let sample_bytes: u64 = header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u64).sum();
        let bytes = crate::budget::times(crate::budget::times(w, h), sample_bytes);
        let what = format!("its {w}x{h} data window with {} channels", header.channels.list.len());
        crate::budget::check_file(path, what, bytes)?;
    }
    Ok(())
}

/// Reads a frame written by [`write_frame`] (colour from `color.exr`, layers from `ids.exr`).
pub fn read_frame(dir: &Path) -> Result<Frame> {
    let cpath = dir.join("color.exr");
    let folder = crate::util::open_folder(dir)?;
    let (w, h, chans) = read_channels(&folder, dir, "color.exr")?;
    let get = |name: &str| -> Result<Vec<f32>> {
        let (_, s) =
            chans.iter().find(|(n, _)| n == name).ok_or_else(|| exr_err(&cpath, format!("no channel {name}")))?;
        Ok(s.values_as_f32().collect())
    };
    let (r, g, b) = (get("R")?, get("G")?, get("B")?);
    let color = (0..w * h).map(|i| Vec3::new(r[i], g[i], b[i])).collect();
    let ipath = dir.join("ids.exr");
    let (iw, ih, mut ichans) = read_channels(&folder, dir, "ids.exr")?;
    if (iw, ih) != (w, h) {
        return Err(exr_err(&ipath, format!("size {iw}x{ih} differs from color.exr's {w}x{h}")));
    }
    ichans.sort_by_key(|(n, _)| n.trim_start_matches("layer").parse::<u32>().unwrap_or(u32::MAX));
    let mut ids = Vec::new();
    for (k, (name, s)) in ichans.into_iter().enumerate() {
        if name != format!("layer{k}") {
            return Err(exr_err(&ipath, format!("unexpected channel '{name}' (want layer{k})")));
        }
        match s {
            FlatSamples::U32(v) => ids.push(v),
            _ => return Err(exr_err(&ipath, format!("channel {name} is not u32"))),
        }
    }
    if ids.is_empty() {
        return Err(exr_err(&ipath, "no ID layers"));
    }
    Ok(Frame { width: w as u32, height: h as u32, color, ids })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_files_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let frame = Frame {
            width: 3,
            height: 2,
            color: (0..6).map(|i| Vec3::new(i as f32 * 0.1, 0.5, 2.0)).collect(),
            ids: vec![vec![1, 2, 3, 4, 5, u32::MAX], vec![0, 0, 7, 0, 0, 9]],
        };
        write_frame(dir.path(), &frame).unwrap();
        let back = read_frame(dir.path()).unwrap();
        assert_eq!(back, frame);
        assert!(dir.path().join("color.png").is_file());
    }

    #[test]
    fn the_same_frame_gives_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let (width, height) = (256u32, 256u32);
        let n = (width * height) as usize;
        let mut rng = crate::util::Rng::new(3);
        let frame = Frame {
            width,
            height,
            color: (0..n).map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())).collect(),
            ids: vec![(0..n).map(|_| rng.next_u32() % 1000).collect()],
        };
        let bytes = |k: usize| {
            let d = dir.path().join(k.to_string());
            write_frame(&d, &frame).unwrap();
            ["color.exr", "ids.exr"].map(|f| std::fs::read(d.join(f)).unwrap())
        };
        let first = bytes(0);
        for k in 1..4 {
            assert!(bytes(k) == first, "write {k} differs from the first");
        }
    }

    #[test]
    fn missing_frame_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_frame(dir.path()).unwrap_err().to_string();
        assert!(e.contains("color.exr"), "{e}");
    }
}
