//! Comparing two frames (docs/CONVENTIONS.md's error measures): per ID layer the mismatch rate and
//! its explained/unexplained split (3 × 3 rule), FLIP mean and percentiles and PSNR on colour,
//! difference images; with a world and camera, every mismatch classified by the tracer
//! ([`classify`]: tie / edge / pvs / real), which is what gates read. A library API (tests and
//! users' CI call it) behind `mirrorvis compare`, `verify` and `snapshot`.

pub mod classify;
pub mod tolerance;

pub use classify::{classify_mismatches, ClassCounts, Classified, MismatchClass};

use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::output::{srgb8, write_png_rgb8};
use crate::tracer::Frame;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LayerComparison {
    pub layer: usize,
    pub pixels: usize,
    pub mismatched: usize,
    /// Mismatches whose expected id appears in the 3 × 3 neighbourhood of the tested image.
    pub explained: usize,
    pub unexplained: usize,
    pub mismatch_rate: f64,
    pub unexplained_rate: f64,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FrameComparison {
    pub width: u32,
    pub height: u32,
    pub layers: Vec<LayerComparison>,
    pub flip_mean: f64,
    pub flip_p95: f64,
    pub flip_p99: f64,
    /// PSNR of the sRGB 8-bit colour images, in dB (infinite when equal).
    pub psnr_db: f64,
    /// Every mismatch classified by the tracer, where the comparison had a world and camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub classes: Option<Classified>,
}

impl FrameComparison {
    /// Largest 3 × 3-unexplained share over the layers (not a gate: see [`Self::max_real_rate`]).
    pub fn max_unexplained_rate(&self) -> f64 {
        self.layers.iter().map(|l| l.unexplained_rate).fold(0.0, f64::max)
    }

    /// Largest `real` share over the layers, if classified.
    pub fn max_real_rate(&self) -> Option<f64> {
        self.classes.as_ref().map(Classified::max_real_rate)
    }
}

/// [`compare_frames`] plus [`classify_mismatches`]: what `compare --scene`, `verify`,
/// `snapshot` and the tests gate on.
#[allow(clippy::too_many_arguments)]
pub fn compare_and_classify(
    world: &crate::world::World,
    camera: &crate::geometry::Camera,
    depth: u32,
    reference: &Frame,
    test: &Frame,
    sets: Option<&crate::gpu::VisibleSet>,
    tol: &tolerance::ClassifyTolerance,
) -> Result<FrameComparison> {
    let mut c = compare_frames(reference, test)?;
    c.classes = Some(classify_mismatches(world, camera, depth, reference, test, sets, tol)?);
    Ok(c)
}

pub(crate) fn check_sizes(reference: &Frame, test: &Frame) -> Result<()> {
    if (reference.width, reference.height) != (test.width, test.height) {
        return Err(Error::Param {
            field: "frames",
            message: format!(
                "frames differ in size: {}x{} vs {}x{}",
                reference.width, reference.height, test.width, test.height
            ),
        });
    }
    Ok(())
}

/// Compares `test` against `reference`. Layers missing on one side count as all-zero ids.
pub fn compare_frames(reference: &Frame, test: &Frame) -> Result<FrameComparison> {
    check_sizes(reference, test)?;
    let (w, h) = (reference.width as usize, reference.height as usize);
    let n = w * h;
    let zeros = vec![0u32; n];
    let layers = reference.ids.len().max(test.ids.len());
    let mut out = Vec::with_capacity(layers);
    for k in 0..layers {
        let r = reference.ids.get(k).unwrap_or(&zeros);
        let t = test.ids.get(k).unwrap_or(&zeros);
        let (mut mismatched, mut explained) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if r[i] == t[i] {
                    continue;
                }
                mismatched += 1;
                if in_neighbourhood(t, w, h, x, y, r[i]) {
                    explained += 1;
                }
            }
        }
        let unexplained = mismatched - explained;
        out.push(LayerComparison {
            layer: k,
            pixels: n,
            mismatched,
            explained,
            unexplained,
            mismatch_rate: mismatched as f64 / n as f64,
            unexplained_rate: unexplained as f64 / n as f64,
        });
    }
    let (a, b) = (srgb8(reference), srgb8(test));
    let mse = a.iter().zip(&b).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum::<f64>() / a.len() as f64;
    let psnr_db = if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() };
    let (flip_mean, flip_p95, flip_p99, _) = flip(&a, &b, reference.width, reference.height);
    Ok(FrameComparison {
        width: reference.width,
        height: reference.height,
        layers: out,
        flip_mean,
        flip_p95,
        flip_p99,
        psnr_db,
        classes: None,
    })
}

/// Does `id` appear in the 3 × 3 neighbourhood of (x, y) in `ids` (docs/CONVENTIONS.md's
/// "explained" mismatch)?
fn in_neighbourhood(ids: &[u32], w: usize, h: usize, x: usize, y: usize, id: u32) -> bool {
    (y.saturating_sub(1)..(y + 2).min(h))
        .any(|yy| (x.saturating_sub(1)..(x + 2).min(w)).any(|xx| ids[yy * w + xx] == id))
}

/// The unexplained mismatches of one layer: (x, y, expected id, actual id).
pub fn unexplained_pixels(reference: &Frame, test: &Frame, layer: usize) -> Vec<(u32, u32, u32, u32)> {
    let (w, h) = (reference.width as usize, reference.height as usize);
    let zeros = vec![0u32; w * h];
    let r = reference.ids.get(layer).unwrap_or(&zeros);
    let t = test.ids.get(layer).unwrap_or(&zeros);
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if r[i] != t[i] && !in_neighbourhood(t, w, h, x, y, r[i]) {
                out.push((x as u32, y as u32, r[i], t[i]));
            }
        }
    }
    out
}

/// NVIDIA FLIP between two sRGB images: (mean, p95, p99, per-pixel error image as RGB8 heat map).
fn flip(a: &[u8], b: &[u8], w: u32, h: u32) -> (f64, f64, f64, Vec<u8>) {
    let ra = nv_flip::FlipImageRgb8::with_data(w, h, a);
    let rb = nv_flip::FlipImageRgb8::with_data(w, h, b);
    let err = nv_flip::flip(ra, rb, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mut pool = nv_flip::FlipPool::from_image(&err);
    let heat = err.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    (pool.mean() as f64, pool.get_percentile(0.95, true) as f64, pool.get_percentile(0.99, true) as f64, heat)
}

/// Share of pixels whose ID differs between the two frames in at least one layer (a layer
/// missing from one frame counts as background there).
pub fn id_differing_share(a: &Frame, b: &Frame) -> f64 {
    let n = a.ids.first().map_or(0, |l| l.len());
    let layers = a.ids.len().max(b.ids.len());
    let at = |f: &Frame, k: usize, i: usize| f.ids.get(k).map_or(0, |l| l[i]);
    let differing = (0..n).filter(|&i| (0..layers).any(|k| at(a, k, i) != at(b, k, i))).count();
    differing as f64 / n.max(1) as f64
}

/// The FLIP error heat map (magma colour map) of `test` against `reference`, as sRGB8.
pub fn flip_heatmap(reference: &Frame, test: &Frame) -> Vec<u8> {
    flip(&srgb8(reference), &srgb8(test), reference.width, reference.height).3
}

/// ID layer `k` of `test` against `reference` as sRGB8: black where both see nothing, dark grey
/// where they agree, yellow for an explained mismatch, red for an unexplained one.
pub fn id_difference_image(reference: &Frame, test: &Frame, k: usize) -> Vec<u8> {
    let (wu, hu) = (reference.width as usize, reference.height as usize);
    let n = wu * hu;
    let zeros = vec![0u32; n];
    let r = reference.ids.get(k).unwrap_or(&zeros);
    let t = test.ids.get(k).unwrap_or(&zeros);
    let mut img = vec![0u8; n * 3];
    for y in 0..hu {
        for x in 0..wu {
            let i = y * wu + x;
            if r[i] == t[i] {
                let v = if r[i] == 0 { 0 } else { 40 };
                img[3 * i..3 * i + 3].copy_from_slice(&[v, v, v]);
                continue;
            }
            let found = in_neighbourhood(t, wu, hu, x, y, r[i]);
            img[3 * i..3 * i + 3].copy_from_slice(if found { &[255, 200, 0] } else { &[255, 0, 0] });
        }
    }
    img
}

/// The colour of each class in [`class_difference_image`].
pub fn class_colour(c: MismatchClass) -> [u8; 3] {
    match c {
        MismatchClass::Tie => [0, 120, 255],
        MismatchClass::Edge => [255, 200, 0],
        MismatchClass::Pvs => [255, 0, 255],
        MismatchClass::Real => [255, 0, 0],
    }
}

/// ID layer `k` with every mismatch coloured by its class ([`class_colour`]: tie blue, edge
/// yellow, pvs magenta, real red) over black (background) and dark grey (agreeing), as sRGB8.
pub fn class_difference_image(reference: &Frame, classes: &Classified, k: usize) -> Vec<u8> {
    let (w, n) = (reference.width as usize, (reference.width * reference.height) as usize);
    let mut img = vec![0u8; n * 3];
    if let Some(layer) = reference.ids.get(k) {
        for (i, id) in layer.iter().enumerate() {
            if *id != 0 {
                img[3 * i..3 * i + 3].copy_from_slice(&[40, 40, 40]);
            }
        }
    }
    for p in classes.pixels.iter().filter(|p| p.layer == k) {
        let i = p.y as usize * w + p.x as usize;
        img[3 * i..3 * i + 3].copy_from_slice(&class_colour(p.class));
    }
    img
}

/// Writes `difference.png` (FLIP heat map) and per layer `ids-difference-layer<k>.png`: by class
/// ([`class_difference_image`]) where `classes` is given, else by the 3 × 3 rule
/// ([`id_difference_image`]).
pub fn write_difference_images(
    reference: &Frame,
    test: &Frame,
    classes: Option<&Classified>,
    dir: &Path,
) -> Result<()> {
    let (w, h) = (reference.width, reference.height);
    write_png_rgb8(&dir.join("difference.png"), w, h, &flip_heatmap(reference, test))?;
    for k in 0..reference.ids.len().max(test.ids.len()) {
        let img = match classes {
            Some(c) => class_difference_image(reference, c, k),
            None => id_difference_image(reference, test, k),
        };
        write_png_rgb8(&dir.join(format!("ids-difference-layer{k}.png")), w, h, &img)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn frame(ids: Vec<u32>, c: f32) -> Frame {
        Frame { width: 4, height: 4, color: vec![Vec3::splat(c); 16], ids: vec![ids] }
    }

    #[test]
    fn explained_and_unexplained_mismatches() {
        let mut a = vec![1u32; 16];
        a[5] = 2; // the reference sees 2 at (1, 1)
        let mut b = vec![1u32; 16];
        b[6] = 2; // the test sees it one pixel to the right: explained at (1,1), and (2,1) too
        let c = compare_frames(&frame(a.clone(), 0.5), &frame(b, 0.5)).unwrap();
        assert_eq!(c.layers[0].mismatched, 2);
        assert_eq!(c.layers[0].unexplained, 0);
        let mut d = vec![1u32; 16];
        d[5] = 9;
        let c = compare_frames(&frame(a, 0.5), &frame(d, 0.5)).unwrap();
        assert_eq!((c.layers[0].mismatched, c.layers[0].unexplained), (1, 1));
        assert!((c.layers[0].unexplained_rate - 1.0 / 16.0).abs() < 1e-12);
    }

    #[test]
    fn difference_images_colour_each_pixel_by_what_differs() {
        // Row 0: background, agreement, the reference's id one pixel over (explained), an id
        // nowhere near (unexplained).
        let mut a = vec![1u32; 16];
        let mut b = vec![1u32; 16];
        a[0] = 0;
        b[0] = 0;
        (a[2], b[3]) = (7, 7);
        (a[3], b[2]) = (1, 1);
        a[12] = 9;
        let img = id_difference_image(&frame(a.clone(), 0.5), &frame(b.clone(), 0.5), 0);
        assert_eq!(img.len(), 16 * 3);
        let px = |i: usize| [img[3 * i], img[3 * i + 1], img[3 * i + 2]];
        assert_eq!((px(0), px(1), px(2)), ([0; 3], [40; 3], [255, 200, 0]));
        assert_eq!(px(12), [255, 0, 0]);
        // A layer only one frame has counts as background in the other.
        assert_eq!(id_difference_image(&frame(a, 0.5), &frame(b, 0.5), 1), vec![0; 48]);
        // FLIP's heat map: one value per channel, darker where the colours agree.
        let (dark, light) = (frame(vec![1; 16], 0.0), frame(vec![1; 16], 1.0));
        let (same, apart) = (flip_heatmap(&dark, &dark), flip_heatmap(&dark, &light));
        assert_eq!((same.len(), apart.len()), (48, 48));
        let sum = |v: &[u8]| v.iter().map(|&c| c as u32).sum::<u32>();
        assert!(sum(&apart) > sum(&same), "{} vs {}", sum(&apart), sum(&same));
    }

    #[test]
    fn class_images_colour_each_class_and_the_files_are_written() {
        use classify::{Classified, ClassifiedPixel};
        let colours =
            [MismatchClass::Tie, MismatchClass::Edge, MismatchClass::Pvs, MismatchClass::Real].map(class_colour);
        assert_eq!(colours, [[0, 120, 255], [255, 200, 0], [255, 0, 255], [255, 0, 0]]);
        let mut ids = vec![1u32; 16];
        ids[0] = 0;
        let reference = Frame { width: 4, height: 4, color: vec![Vec3::ZERO; 16], ids: vec![ids.clone(), ids] };
        let at = |x: u32, y: u32, layer: usize, class: MismatchClass| ClassifiedPixel {
            x,
            y,
            layer,
            class,
            reference: 1,
            test: 2,
        };
        let classes = Classified {
            tolerance: Default::default(),
            layers: Vec::new(),
            worst_real: Vec::new(),
            pixels: vec![
                at(1, 0, 0, MismatchClass::Tie),
                at(2, 3, 0, MismatchClass::Real),
                at(3, 1, 1, MismatchClass::Pvs),
            ],
        };
        let img = class_difference_image(&reference, &classes, 0);
        let px = |img: &[u8], x: usize, y: usize| {
            let i = 3 * (y * 4 + x);
            [img[i], img[i + 1], img[i + 2]]
        };
        assert_eq!(img.len(), 48);
        assert_eq!(
            (px(&img, 0, 0), px(&img, 1, 0), px(&img, 2, 3), px(&img, 3, 1)),
            ([0; 3], colours[0], colours[3], [40; 3])
        );
        let img1 = class_difference_image(&reference, &classes, 1);
        assert_eq!((px(&img1, 3, 1), px(&img1, 1, 0)), (colours[2], [40; 3]), "each layer its own pixels");
        let dir = tempfile::tempdir().unwrap();
        write_difference_images(&reference, &reference, Some(&classes), dir.path()).unwrap();
        for name in ["difference.png", "ids-difference-layer0.png", "ids-difference-layer1.png"] {
            let png = image::open(dir.path().join(name)).unwrap().to_rgb8();
            assert_eq!(png.dimensions(), (4, 4), "{name}");
            if name == "ids-difference-layer0.png" {
                assert_eq!(png.get_pixel(2, 3).0, colours[3]);
            }
        }
    }

    #[test]
    fn frames_of_different_sizes_are_refused_with_both_sizes() {
        let f = frame(vec![3; 16], 0.25);
        let tall = Frame { width: 2, height: 8, color: vec![Vec3::ZERO; 16], ids: vec![vec![3; 16]] };
        // Same pixel count, other shape: comparing pixel by pixel would pass in silence.
        for (a, b) in [(&f, &tall), (&tall, &f)] {
            let e = compare_frames(a, b).unwrap_err().to_string();
            assert!(e.contains("frames differ in size") && e.contains("4x4") && e.contains("2x8"), "{e}");
        }
        assert!(check_sizes(&f, &f).is_ok());
    }

    #[test]
    fn identical_frames_have_zero_error() {
        let f = frame(vec![3; 16], 0.25);
        let c = compare_frames(&f, &f).unwrap();
        assert_eq!(c.max_unexplained_rate(), 0.0);
        assert!(c.psnr_db.is_infinite());
        assert!(c.flip_mean.abs() < 1e-6);
        let g = frame(vec![3; 16], 0.9);
        assert!(compare_frames(&f, &g).unwrap().flip_mean > 0.1);
    }

    /// Every measure on an input with a known, non-zero answer (a measure that returned 0 or a
    /// count instead of a rate would fail here).
    #[test]
    fn measures_give_known_answers() {
        // 4 × 4, one layer, both frames see 5 at (2, 2). (0, 0) differs and the test has no 7
        // near it; (3, 3) differs but its 5 is the test's diagonal neighbour.
        let mut r = vec![1u32; 16];
        r[10] = 5;
        let mut b = r.clone();
        r[0] = 7;
        r[15] = 5;
        b[15] = 2;
        let c = compare_frames(&frame(r.clone(), 0.5), &frame(b.clone(), 0.5)).unwrap();
        let l = &c.layers[0];
        assert_eq!((l.mismatched, l.explained, l.unexplained), (2, 1, 1));
        assert_eq!(l.mismatch_rate, 2.0 / 16.0);
        assert_eq!(l.unexplained_rate, 1.0 / 16.0);
        assert_eq!(c.max_unexplained_rate(), 1.0 / 16.0);
        assert_eq!(c.max_real_rate(), None, "not classified without a world");
        assert_eq!(unexplained_pixels(&frame(r, 0.5), &frame(b, 0.5), 0), vec![(0, 0, 7, 1)]);
        // Classified, the gate reads the classes' largest real share (layer 1's here).
        let layer = |layer: usize, real: usize| classify::LayerClasses {
            layer,
            pixels: 16,
            counts: classify::ClassCounts { real, ..Default::default() },
            real_rate: real as f64 / 16.0,
            pvs_rate: 0.0,
        };
        let classes = classify::Classified {
            tolerance: Default::default(),
            layers: vec![layer(0, 1), layer(1, 3)],
            worst_real: Vec::new(),
            pixels: Vec::new(),
        };
        let c = FrameComparison { classes: Some(classes), ..c };
        assert_eq!(c.max_real_rate(), Some(3.0 / 16.0));
    }

    #[test]
    fn neighbourhood_is_three_by_three_and_clipped_at_the_border() {
        let mut ids = vec![0u32; 16];
        ids[2 * 4 + 2] = 9; // (2, 2)
        assert!(in_neighbourhood(&ids, 4, 4, 1, 1, 9) && in_neighbourhood(&ids, 4, 4, 3, 3, 9));
        assert!(!in_neighbourhood(&ids, 4, 4, 0, 0, 9) && !in_neighbourhood(&ids, 4, 4, 0, 2, 9));
        ids[3] = 4; // (3, 0): the top-right corner sees only its clipped block
        assert!(in_neighbourhood(&ids, 4, 4, 2, 1, 4) && !in_neighbourhood(&ids, 4, 4, 1, 0, 4));
    }

    #[test]
    fn psnr_and_flip_on_known_inputs() {
        // One of 16 pixels black against white in all three channels: MSE = 255² / 16.
        let white = frame(vec![1; 16], 1.0);
        let mut one_black = white.clone();
        one_black.color[5] = Vec3::ZERO;
        let c = compare_frames(&white, &one_black).unwrap();
        assert!((c.psnr_db - 10.0 * 16f64.log10()).abs() < 1e-9, "{}", c.psnr_db);
        // FLIP: 0 for equal images, grows with the difference, and black against white is
        // (nearly) its maximum of 1.
        let black = frame(vec![1; 16], 0.0);
        let full = compare_frames(&white, &black).unwrap().flip_mean;
        let grey = compare_frames(&white, &frame(vec![1; 16], 0.8)).unwrap().flip_mean;
        assert!(full > 0.9 && full <= 1.0, "{full}");
        assert!(grey > 0.01 && grey < full, "{grey}");
        assert!(c.flip_mean > 0.0 && c.flip_mean < full);
        assert_eq!(compare_frames(&white, &white).unwrap().flip_mean, 0.0);
    }

    #[test]
    fn id_differing_share_counts_any_layer_as_a_rate() {
        let a =
            Frame { width: 2, height: 2, color: vec![Vec3::ZERO; 4], ids: vec![vec![1, 1, 1, 1], vec![0, 0, 2, 0]] };
        let mut b = a.clone();
        b.ids[0][0] = 3;
        b.ids.truncate(1); // a missing layer counts as background: pixel 2 differs there
        assert_eq!(id_differing_share(&a, &b), 0.5);
    }
}
