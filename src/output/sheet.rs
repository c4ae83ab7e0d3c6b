//! Contact sheets: sRGB8 images of one size tiled in a grid, each shrunk by an integer box
//! filter (walk contact sheets, the demo's side-by-side report images).

/// Tiles `images` (each `w × h` RGB8) into `cols` columns, every image shrunk by `shrink` (≥ 1)
/// with a 2-pixel dark gutter. Returns (width, height, pixels).
pub fn tile(images: &[&[u8]], w: u32, h: u32, cols: u32, shrink: u32) -> (u32, u32, Vec<u8>) {
    let shrink = shrink.max(1);
    let (tw, th) = ((w / shrink).max(1), (h / shrink).max(1));
    let cols = cols.clamp(1, images.len().max(1) as u32);
    let rows = (images.len() as u32).div_ceil(cols).max(1);
    let gutter = 2;
    let (sw, sh) = (cols * tw + (cols + 1) * gutter, rows * th + (rows + 1) * gutter);
    let mut out = vec![24u8; (sw * sh * 3) as usize];
    for (k, img) in images.iter().enumerate() {
        let (cx, cy) = (k as u32 % cols, k as u32 / cols);
        let (ox, oy) = (gutter + cx * (tw + gutter), gutter + cy * (th + gutter));
        for y in 0..th {
            for x in 0..tw {
                let mut acc = [0u32; 3];
                for dy in 0..shrink {
                    for dx in 0..shrink {
                        let (sx, sy) = ((x * shrink + dx).min(w - 1), (y * shrink + dy).min(h - 1));
                        let i = ((sy * w + sx) * 3) as usize;
                        for c in 0..3 {
                            acc[c] += img[i + c] as u32;
                        }
                    }
                }
                let o = (((oy + y) * sw + ox + x) * 3) as usize;
                for c in 0..3 {
                    out[o + c] = (acc[c] / (shrink * shrink)) as u8;
                }
            }
        }
    }
    (sw, sh, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_in_a_grid_and_averages_blocks() {
        let white = vec![255u8; 4 * 4 * 3];
        let mut checker = vec![0u8; 4 * 4 * 3];
        for p in (0..16).filter(|p| (p % 4 + p / 4) % 2 == 0) {
            checker[p * 3..p * 3 + 3].copy_from_slice(&[255, 255, 255]);
        }
        let (w, h, px) = tile(&[&white, &checker, &white], 4, 4, 2, 2);
        assert_eq!((w, h), (2 * 2 + 3 * 2, 2 * 2 + 3 * 2));
        assert_eq!(px.len(), (w * h * 3) as usize);
        // Image 0 at (2, 2): white; image 1 at (6, 2): the checker averages to mid grey.
        assert_eq!(px[((2 * w + 2) * 3) as usize], 255);
        assert_eq!(px[((2 * w + 6) * 3) as usize], 127);
        // The empty fourth slot and the gutters stay dark.
        assert_eq!(px[((6 * w + 6) * 3) as usize], 24);
    }
}
