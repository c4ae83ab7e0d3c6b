//! Camera paths: a manifest's keyframes sampled into frames by a Catmull–Rom spline through the
//! eyes and the targets (uniform in keyframe segments; the end keyframes are repeated).

use glam::Vec3;

use crate::scene::model::{CameraPath, ViewSpec};

fn catmull_rom(p0: Vec3, p1: Vec3, p2: Vec3, p3: Vec3, t: f32) -> Vec3 {
    let (t2, t3) = (t * t, t * t * t);
    0.5 * (2.0 * p1 + (p2 - p0) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3)
}

/// The path's `frames` views; the first and last are its first and last keyframes.
pub fn path_views(path: &CameraPath) -> Vec<ViewSpec> {
    let k = &path.keyframes;
    let segments = k.len() - 1;
    (0..path.frames)
        .map(|i| {
            let u = i as f32 / (path.frames - 1).max(1) as f32 * segments as f32;
            // The last frame is the last keyframe itself (t = 0 of its own segment, up and all).
            let s = (u.floor() as usize).min(segments);
            let t = u - s as f32;
            let at = |j: isize| &k[j.clamp(0, k.len() as isize - 1) as usize];
            let (a, b, c, d) = (at(s as isize - 1), at(s as isize), at(s as isize + 1), at(s as isize + 2));
            ViewSpec {
                eye: catmull_rom(a.eye, b.eye, c.eye, d.eye, t),
                target: catmull_rom(a.target, b.target, c.target, d.target, t),
                up: b.up,
                vfov_deg: b.vfov_deg + (c.vfov_deg - b.vfov_deg) * t,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_every_keyframe() {
        let v = |x: f32| ViewSpec {
            eye: Vec3::new(x, 1.0, x * x),
            target: Vec3::new(x, 1.0, 10.0),
            up: Vec3::Y,
            vfov_deg: 60.0,
        };
        let path = CameraPath { keyframes: vec![v(0.0), v(1.0), v(3.0), v(4.0)], frames: 13 };
        let views = path_views(&path);
        assert_eq!(views.len(), 13);
        // 13 frames over 3 segments: keyframes at frames 0, 4, 8, 12.
        for (f, key) in [(0, 0), (4, 1), (8, 2), (12, 3)] {
            assert!((views[f].eye - path.keyframes[key].eye).length() < 1e-5, "frame {f}");
        }
        // No jumps: a frame step stays well under a keyframe segment.
        let longest = path.keyframes.windows(2).map(|k| (k[1].eye - k[0].eye).length()).fold(0.0, f32::max);
        for w in views.windows(2) {
            assert!((w[1].eye - w[0].eye).length() < 0.6 * longest, "{} → {}", w[0].eye, w[1].eye);
        }
    }

    #[test]
    fn frames_between_keyframes_follow_the_spline_and_the_field_of_view_blends_linearly() {
        // Evenly spaced keyframes on a line: the inner segment moves linearly (Catmull-Rom
        // reproduces uniform motion); the end segments repeat their end keyframe, which gives
        // 0.4375 and 2.5625 at their midpoints (the spline worked out by hand).
        let v = |x: f32, fov: f32, up: Vec3| ViewSpec {
            eye: Vec3::new(x, 0.0, 0.0),
            target: Vec3::new(x, 0.0, -1.0),
            up,
            vfov_deg: fov,
        };
        let path = CameraPath {
            keyframes: vec![v(0.0, 40.0, Vec3::Y), v(1.0, 60.0, Vec3::Z), v(2.0, 50.0, Vec3::X), v(3.0, 50.0, Vec3::Y)],
            frames: 13,
        };
        let views = path_views(&path);
        for (frame, x) in [(2, 0.4375), (5, 1.25), (6, 1.5), (7, 1.75), (10, 2.5625), (12, 3.0)] {
            let e = views[frame].eye;
            assert!((e.x - x).abs() < 1e-5 && e.y.abs() < 1e-6, "frame {frame}: {e}, want x = {x}");
            assert!((views[frame].target - (e - Vec3::Z)).length() < 1e-5, "frame {frame}: the target rides along");
        }
        // The field of view blends within a segment; up is the segment's first keyframe's.
        for (frame, fov, up) in [(1, 45.0, Vec3::Y), (6, 55.0, Vec3::Z), (9, 50.0, Vec3::X)] {
            assert!((views[frame].vfov_deg - fov).abs() < 1e-4, "frame {frame}: {}", views[frame].vfov_deg);
            assert_eq!(views[frame].up, up, "frame {frame}");
        }
        // The last frame is the last keyframe, its up vector included.
        assert_eq!((views[12].up, views[12].vfov_deg), (Vec3::Y, 50.0));
        let one = CameraPath { keyframes: path.keyframes[..2].to_vec(), frames: 1 };
        assert_eq!(path_views(&one).len(), 1);
        assert_eq!(path_views(&one)[0].eye, path.keyframes[0].eye);
    }
}
