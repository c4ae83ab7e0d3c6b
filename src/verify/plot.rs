//! The sweep's scatter plots, written directly as SVG (ARCHITECTURE.md says why no plotting
//! crate): a linear x axis with round ticks, a logarithmic error axis by decades with zero on a
//! floor, the Pareto front joined, and each point's label placed where it covers no other label
//! or point.
//!
//! Text widths are estimated from the character count (no font is at hand), so placement keeps
//! a pixel of slack around every label.

use std::fmt::Write as _;

/// Canvas and margin (the axes area is the canvas less the margin on every side).
const W: f64 = 640.0;
const H: f64 = 420.0;
const M: f64 = 60.0;
/// Estimated advance of one character at font-size 12, and a label's box height and baseline.
const CHAR_W: f64 = 7.0;
const LABEL_H: f64 = 13.0;
const ASCENT: f64 = 10.0;
const POINT_R: f64 = 5.0;
/// Vertical room one y-axis label needs, and the horizontal gap between x-axis labels.
const Y_LABEL_PITCH: f64 = 16.0;
const X_LABEL_GAP: f64 = 8.0;

/// Beyond these the range is clamped or widened: a tick value or step must stay a finite,
/// normal f64 (10^±308 has no room for a multiple of the step).
const MAX_ABS: f64 = 1e300;
const MIN_SPAN: f64 = 1e-280;
const MIN_TICKS: i64 = 4;
const MAX_TICKS: i64 = 8;
/// Step mantissas as (integer, power-of-ten shift): 1, 2, 2.5 (= 25 × 10^-1) and 5.
const MANTISSAS: [(i64, i32); 4] = [(1, 0), (2, 0), (25, -1), (5, 0)];

/// Round ticks covering a range: values, their labels and the step between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    pub values: Vec<f64>,
    pub labels: Vec<String>,
    pub step: f64,
}

/// Ticks at multiples of 1, 2, 2.5 or 5 × 10^k: 4 to 8 of them, the outer ones at or beyond
/// `lo` and `hi` (an axis spans first to last). Any input gives finite ticks: non-finite bounds
/// are dropped, a degenerate range is widened around its value, huge bounds are clamped.
pub fn nice_ticks(lo: f64, hi: f64) -> Ticks {
    let (lo, hi) = tick_range(lo, hi);
    let k0 = ((hi - lo) / MAX_TICKS as f64).log10().floor() as i32 - 1;
    // From a step of a tenth of span/8 (over 8 ticks) up to ten times it (under 4): some step
    // in between gives 4..=8. Prefer about 6 ticks, and 1, 2 or 5 over 2.5.
    let mut best: Option<(f64, i64, i32, i64, i64)> = None;
    for k in k0..=k0 + 3 {
        for (q, shift) in MANTISSAS {
            let p = k + shift;
            let (i0, i1) = cover(lo, hi, q, p);
            let n = i1 - i0 + 1;
            if !(MIN_TICKS..=MAX_TICKS).contains(&n) {
                continue;
            }
            let score = (n - 6).abs() as f64 + if q == 25 { 0.5 } else { 0.0 };
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, q, p, i0, i1));
            }
        }
    }
    match best {
        Some((_, q, p, i0, i1)) => {
            let n: Vec<i64> = (i0..=i1).map(|i| i * q).collect();
            // Fixed notation while labels stay short; otherwise each label in its own exponent.
            let max_exp = n.iter().map(|&v| digits(v) as i32 - 1 + p).max().unwrap_or(0);
            let fixed = p >= -5 && max_exp <= 5;
            Ticks {
                values: n.iter().map(|&v| decimal(v, p)).collect(),
                labels: n.iter().map(|&v| if fixed { fixed_label(v, p) } else { sci_label(v, p) }).collect(),
                step: decimal(q, p),
            }
        }
        // Unreachable by the argument above; two end ticks rather than a panic.
        None => Ticks { values: vec![lo, hi], labels: vec![format!("{lo}"), format!("{hi}")], step: hi - lo },
    }
}

/// A finite range with room for ticks: non-finite bounds dropped, bounds ordered and clamped to
/// ±1e300, a (near-)single value widened by a tenth of it without crossing zero (a non-negative
/// measure keeps a non-negative axis), zero alone widened to 0..1.
fn tick_range(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) => (lo, hi),
        (true, false) => (lo, lo),
        (false, true) => (hi, hi),
        (false, false) => (0.0, 1.0),
    };
    let (lo, hi) = (lo.min(hi).clamp(-MAX_ABS, MAX_ABS), lo.max(hi).clamp(-MAX_ABS, MAX_ABS));
    let mid = lo / 2.0 + hi / 2.0;
    if hi - lo > (mid.abs() * 1e-9).max(MIN_SPAN) {
        return (lo, hi);
    }
    if mid == 0.0 {
        return (0.0, 1.0);
    }
    let d = (mid.abs() * 0.1).max(MIN_SPAN);
    let lo = if lo >= 0.0 { (lo - d).max(0.0) } else { lo - d };
    let hi = if hi <= 0.0 { (hi + d).min(0.0) } else { hi + d };
    (lo, hi)
}

/// The multiples i0..=i1 of the step q × 10^p whose values reach `lo` and `hi` (checked on
/// the values themselves, as the quotients round).
fn cover(lo: f64, hi: f64, q: i64, p: i32) -> (i64, i64) {
    let step = decimal(q, p);
    let (mut i0, mut i1) = ((lo / step).floor() as i64, (hi / step).ceil() as i64);
    while decimal(i0 * q, p) > lo {
        i0 -= 1;
    }
    while decimal(i1 * q, p) < hi {
        i1 += 1;
    }
    (i0, i1)
}

/// n × 10^p as the nearest f64 (parsed from its decimal text, so 3 × 10^-1 is 0.3, not
/// 0.30000000000000004).
fn decimal(n: i64, p: i32) -> f64 {
    format!("{n}e{p}").parse().unwrap_or(0.0)
}

fn digits(n: i64) -> usize {
    n.unsigned_abs().to_string().len()
}

/// n / 10^decimals written exactly, trailing zeros dropped ("0.5", not "0.50").
fn scaled(n: i64, decimals: usize) -> String {
    let padded = format!("{:0>width$}", n.unsigned_abs(), width = decimals + 1);
    let (int, frac) = padded.split_at(padded.len() - decimals);
    let frac = frac.trim_end_matches('0');
    let sign = if n < 0 { "-" } else { "" };
    if frac.is_empty() {
        format!("{sign}{int}")
    } else {
        format!("{sign}{int}.{frac}")
    }
}

fn fixed_label(n: i64, p: i32) -> String {
    if n == 0 {
        "0".into()
    } else if p >= 0 {
        format!("{n}{}", "0".repeat(p as usize))
    } else {
        scaled(n, (-p) as usize)
    }
}

fn sci_label(n: i64, p: i32) -> String {
    if n == 0 {
        return "0".into();
    }
    let d = digits(n) - 1;
    format!("{}e{}", scaled(n, d), d as i32 + p)
}

/// Text for SVG character data and attribute values.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

fn text_width(s: &str) -> f64 {
    s.chars().count() as f64 * CHAR_W
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn at(x0: f64, y0: f64, w: f64, h: f64) -> Rect {
        Rect { x0, y0, x1: x0 + w, y1: y0 + h }
    }

    fn grown(&self, d: f64) -> Rect {
        Rect { x0: self.x0 - d, y0: self.y0 - d, x1: self.x1 + d, y1: self.y1 + d }
    }

    /// The area shared with `o`; rectangles that only touch share none.
    fn overlap(&self, o: &Rect) -> f64 {
        let w = self.x1.min(o.x1) - self.x0.max(o.x0);
        let h = self.y1.min(o.y1) - self.y0.max(o.y0);
        if w > 0.0 && h > 0.0 {
            w * h
        } else {
            0.0
        }
    }

    fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

/// Label boxes around a point at (cx, cy), in order of preference: right, left, above, below
/// and the diagonals beside it, then columns stacked above and below those (`true`: far from
/// the point, drawn with a leader line).
fn candidates(cx: f64, cy: f64, w: f64) -> Vec<(Rect, bool)> {
    let (h, g, d) = (LABEL_H, POINT_R + 3.0, POINT_R + 1.0);
    let mut out = vec![
        (Rect::at(cx + g, cy - h / 2.0, w, h), false),
        (Rect::at(cx - g - w, cy - h / 2.0, w, h), false),
        (Rect::at(cx - w / 2.0, cy - g - h, w, h), false),
        (Rect::at(cx - w / 2.0, cy + g, w, h), false),
        (Rect::at(cx + d, cy - d - h, w, h), false),
        (Rect::at(cx - d - w, cy - d - h, w, h), false),
        (Rect::at(cx + d, cy + d, w, h), false),
        (Rect::at(cx - d - w, cy + d, w, h), false),
    ];
    for k in 1..=3 {
        let dy = k as f64 * (h + 2.0);
        out.extend([
            (Rect::at(cx + g, cy - h / 2.0 - dy, w, h), true),
            (Rect::at(cx + g, cy - h / 2.0 + dy, w, h), true),
            (Rect::at(cx - g - w, cy - h / 2.0 - dy, w, h), true),
            (Rect::at(cx - g - w, cy - h / 2.0 + dy, w, h), true),
            (Rect::at(cx - w / 2.0, cy - g - h - dy, w, h), true),
            (Rect::at(cx - w / 2.0, cy + g + dy, w, h), true),
        ]);
    }
    out
}

/// A label box per point (same order), placed greedily: Pareto points first, then the rest, each
/// at its first candidate that stays inside `area` and overlaps no placed label and no point;
/// where none does, at the candidate overlapping least (the first of equals).
fn place_labels(centres: &[(f64, f64)], widths: &[f64], front: &[bool], area: Rect) -> Vec<(Rect, bool)> {
    let points: Vec<Rect> =
        centres.iter().map(|&(x, y)| Rect::at(x - POINT_R, y - POINT_R, 2.0 * POINT_R, 2.0 * POINT_R)).collect();
    let mut order: Vec<usize> = (0..centres.len()).collect();
    order.sort_by_key(|&i| !front[i]);
    let mut placed: Vec<Option<(Rect, bool)>> = vec![None; centres.len()];
    let mut taken: Vec<Rect> = Vec::new();
    for i in order.into_iter().filter(|&i| widths[i] > 0.0) {
        let (cx, cy) = centres[i];
        let cost = |r: &Rect| {
            let r = r.grown(1.0);
            let outside = r.area() - r.overlap(&area);
            outside + taken.iter().chain(&points).map(|o| r.overlap(o)).sum::<f64>()
        };
        let mut best: Option<((Rect, bool), f64)> = None;
        for c in candidates(cx, cy, widths[i]) {
            let k = cost(&c.0);
            if best.is_none_or(|b| k < b.1) {
                best = Some((c, k));
            }
            if k == 0.0 {
                break;
            }
        }
        if let Some((c, _)) = best {
            taken.push(c.0);
            placed[i] = Some(c);
        }
    }
    placed.into_iter().map(|p| p.unwrap_or((Rect::at(0.0, 0.0, 0.0, 0.0), false))).collect()
}

/// A scatter plot as SVG: points labelled, the Pareto front joined, axes with ticks. Points
/// whose x or y is NaN or infinite are left out; y ≤ 0 sits on the zero floor.
pub fn plot_svg(title: &str, x_label: &str, y_label: &str, points: &[(f64, f64, String, bool)]) -> String {
    let points: Vec<&(f64, f64, String, bool)> = points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let (xlo, xhi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    // The x axis spans its outer round ticks (an empty plot gets 0..1).
    let xt = nice_ticks(xlo, xhi);
    let x0 = xt.values.first().copied().unwrap_or(0.0);
    let x1 = xt.values.last().copied().filter(|&x| x > x0).unwrap_or(x0 + 1.0);
    // The y axis (an error rate) is logarithmic: errors span orders of magnitude. Zero, which
    // has no logarithm, sits on a floor a decade below the smallest positive value, labelled 0.
    let positive = points.iter().map(|p| p.1).filter(|&y| y > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (1e-3, 1e-3) };
    let floor_decade = lo.log10().floor() - 1.0;
    let (y0, y1) = (floor_decade, hi.log10().ceil().max(floor_decade + 1.0));
    let ly = |y: f64| if y > 0.0 { y.log10().max(y0) } else { y0 };
    let (pw, ph) = (W - 2.0 * M, H - 2.0 * M);
    let px = |x: f64| M + (x.clamp(x0, x1) - x0) / (x1 - x0) * pw;
    let py = |y: f64| H - M - (ly(y) - y0) / (y1 - y0) * ph;

    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n", W / 2.0, escape(title));
    let _ = writeln!(s, "<line x1=\"{M}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/><line x1=\"{M}\" y1=\"{M}\" x2=\"{M}\" y2=\"{}\" stroke=\"black\"/>", H - M, W - M, H - M, H - M);
    // Every tick marked; labels thinned to every n-th where they would run into each other.
    let widest = xt.labels.iter().map(|l| text_width(l)).fold(0.0, f64::max);
    let pitch = pw / (xt.values.len().max(2) - 1) as f64;
    let every = ((widest + X_LABEL_GAP) / pitch).ceil().max(1.0) as usize;
    for (k, (&v, label)) in xt.values.iter().zip(&xt.labels).enumerate() {
        let x = px(v);
        let _ =
            writeln!(s, "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"black\"/>", H - M, H - M + 5.0);
        if k % every == 0 {
            let _ = writeln!(
                s,
                "<text class=\"xtick\" x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
                H - M + 18.0
            );
        }
    }
    let decades = (y1 - y0) as i64;
    let every = (Y_LABEL_PITCH / (ph / decades as f64)).ceil().max(1.0) as i64;
    for k in (0..=decades).step_by(every as usize) {
        let decade = y0 as i64 + k;
        let y = H - M - k as f64 / decades as f64 * ph;
        let label = match decade {
            _ if k == 0 => "0".to_string(),
            0 => "1".to_string(),
            d => format!("1e{d}"),
        };
        let _ = writeln!(s, "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{M}\" y2=\"{y:.1}\" stroke=\"black\"/><text class=\"ytick\" x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>", M - 5.0, M - 7.0, y + 4.0);
    }
    let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text><text x=\"14\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 14 {})\">{}</text>", W / 2.0, H - 16.0, escape(x_label), H / 2.0, H / 2.0, escape(y_label));

    let centres: Vec<(f64, f64)> = points.iter().map(|p| (px(p.0), py(p.1))).collect();
    let mut front: Vec<usize> = (0..points.len()).filter(|&i| points[i].3).collect();
    front.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    if front.len() >= 2 {
        let poly: Vec<String> = front.iter().map(|&i| format!("{:.1},{:.1}", centres[i].0, centres[i].1)).collect();
        let _ = writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#d62728\" stroke-width=\"2\"/>",
            poly.join(" ")
        );
    }
    for (p, &(cx, cy)) in points.iter().zip(&centres) {
        let fill = if p.3 { "#d62728" } else { "#1f77b4" };
        let _ = writeln!(s, "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"{POINT_R}\" fill=\"{fill}\"/>");
    }
    let widths: Vec<f64> = points.iter().map(|p| text_width(&p.2)).collect();
    let flags: Vec<bool> = points.iter().map(|p| p.3).collect();
    let area = Rect { x0: M, y0: M, x1: W - M, y1: H - M };
    let labels = place_labels(&centres, &widths, &flags, area);
    for (p, (&(cx, cy), &(r, far))) in points.iter().zip(centres.iter().zip(&labels)) {
        if p.2.is_empty() {
            continue;
        }
        if far {
            // From the circle's edge to the box's nearest point.
            let (nx, ny) = (cx.clamp(r.x0, r.x1), cy.clamp(r.y0, r.y1));
            let len = ((nx - cx).powi(2) + (ny - cy).powi(2)).sqrt();
            if len > POINT_R + 1.0 {
                let (sx, sy) = (cx + (nx - cx) / len * POINT_R, cy + (ny - cy) / len * POINT_R);
                let _ = writeln!(s, "<line x1=\"{sx:.1}\" y1=\"{sy:.1}\" x2=\"{nx:.1}\" y2=\"{ny:.1}\" stroke=\"#888\" stroke-width=\"0.75\"/>");
            }
        }
        let _ =
            writeln!(s, "<text class=\"label\" x=\"{:.1}\" y=\"{:.1}\">{}</text>", r.x0, r.y0 + ASCENT, escape(&p.2));
    }
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The invariants every tick set keeps: 4..=8 finite ticks, strictly increasing, each a
    /// whole multiple of the step, covering [lo, hi], labels that read back as the values.
    fn check_ticks(lo: f64, hi: f64, t: &Ticks) -> std::result::Result<(), String> {
        let n = t.values.len();
        if !(4..=8).contains(&n) || t.labels.len() != n {
            return Err(format!("{n} ticks for {lo}..{hi}: {t:?}"));
        }
        if !t.step.is_finite() || t.step <= 0.0 || t.values.iter().any(|v| !v.is_finite()) {
            return Err(format!("non-finite ticks for {lo}..{hi}: {t:?}"));
        }
        if t.values.windows(2).any(|w| w[1] <= w[0]) {
            return Err(format!("not increasing for {lo}..{hi}: {t:?}"));
        }
        for (v, l) in t.values.iter().zip(&t.labels) {
            let k = v / t.step;
            if (k - k.round()).abs() > 1e-6 {
                return Err(format!("{v} is not a multiple of {} ({lo}..{hi})", t.step));
            }
            let back: f64 = l.parse().map_err(|_| format!("label {l} does not parse"))?;
            if (back - v).abs() > 1e-9 * t.step.max(v.abs()) {
                return Err(format!("label {l} for {v}"));
            }
        }
        let m = mantissa(t.step);
        if ![1.0, 2.0, 2.5, 5.0].contains(&m) {
            return Err(format!("step {} is not 1, 2, 2.5 or 5 × 10^k", t.step));
        }
        let (a, b) = (lo.min(hi).clamp(-MAX_ABS, MAX_ABS), lo.max(hi).clamp(-MAX_ABS, MAX_ABS));
        if t.values[0] > a || t.values[n - 1] < b {
            return Err(format!("{:?} does not cover {lo}..{hi}", t.values));
        }
        Ok(())
    }

    /// The leading decimal digits of a step (1, 2, 2.5 or 5 for a round one).
    fn mantissa(x: f64) -> f64 {
        let m = x / 10f64.powi(x.log10().floor() as i32);
        (m * 1e6).round() / 1e6
    }

    #[test]
    fn ticks_are_round_and_cover_a_table_of_ranges() {
        let table: &[(f64, f64, Option<&[&str]>)] = &[
            (0.344, 19.94, Some(&["0", "5", "10", "15", "20"])),
            (0.0, 1.0, Some(&["0", "0.2", "0.4", "0.6", "0.8", "1"])),
            (1e-7, 3e-7, Some(&["1e-7", "1.5e-7", "2e-7", "2.5e-7", "3e-7"])),
            (1234.0, 98765.0, Some(&["0", "20000", "40000", "60000", "80000", "100000"])),
            (-20.0, -3.0, Some(&["-20", "-15", "-10", "-5", "0"])),
            (-3.7, 12.2, None),
            (-1e-3, -2e-4, None),
            (0.25, 0.9, None),
            (5.0, 5.0, None),
            (0.0, 0.0, None),
            (-7.5, -7.5, None),
            (1e-300, 1e-300, None),
            (-1e300, 1e300, None),
            (f64::MAX, f64::MAX, None),
            (f64::MIN, f64::MAX, None),
            (5e-324, 1e-323, None),
            (1.0, 1.0 + 1e-12, None),
            (19.94, 0.344, None),
        ];
        for &(lo, hi, want) in table {
            let t = nice_ticks(lo, hi);
            check_ticks(lo, hi, &t).unwrap();
            if let Some(want) = want {
                assert_eq!(t.labels, want, "{lo}..{hi}");
            }
        }
        // A single value lies inside its ticks, which keep its sign; zero alone gets 0..1.
        let t = nice_ticks(5.0, 5.0);
        assert!(t.values[0] < 5.0 && *t.values.last().unwrap() > 5.0 && t.values[0] >= 0.0, "{t:?}");
        assert_eq!(nice_ticks(0.0, 0.0).labels, ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
        assert!(*nice_ticks(-7.5, -7.5).values.last().unwrap() <= 0.0);
        assert_eq!(nice_ticks(0.0, 0.75).labels, ["0", "0.2", "0.4", "0.6", "0.8"]);
        assert_eq!(nice_ticks(0.0, 1.25).labels, ["0", "0.25", "0.5", "0.75", "1", "1.25"]);
        // Not a finite bound: the other is used, or 0..1.
        check_ticks(3.0, 3.0, &nice_ticks(f64::NAN, 3.0)).unwrap();
        assert_eq!(nice_ticks(f64::NAN, f64::INFINITY), nice_ticks(0.0, 1.0));
        // Labels read as the round decimals, not their nearest f64s' expansions.
        assert_eq!(nice_ticks(0.1, 0.7).labels, ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"]);
        assert_eq!(nice_ticks(0.1, 0.7).values[2], 0.3);
    }

    proptest! {
        #[test]
        fn ticks_of_any_finite_range_are_increasing_round_and_cover_it(a in -1000.0f64..1000.0, b in -1000.0f64..1000.0, e in -250i32..250) {
            let s = 10f64.powi(e);
            let (lo, hi) = (a * s, b * s);
            let t = nice_ticks(lo, hi);
            prop_assert!(check_ticks(lo, hi, &t).is_ok(), "{}", check_ticks(lo, hi, &t).unwrap_err());
        }

        #[test]
        fn ticks_of_any_pair_of_finite_floats_are_finite(lo in any::<f64>(), hi in any::<f64>()) {
            let t = nice_ticks(lo, hi);
            prop_assert!((4..=8).contains(&t.values.len()));
            prop_assert!(t.values.windows(2).all(|w| w[0] < w[1] && w[1].is_finite()));
        }
    }

    /// (x, y, text) of every point label.
    fn label_texts(svg: &str) -> Vec<(f64, f64, String)> {
        svg.match_indices("<text class=\"label\" x=\"")
            .map(|(at, m)| {
                let rest = &svg[at + m.len()..];
                let x = rest.split('"').next().unwrap().parse().unwrap();
                let rest = &rest[rest.find("y=\"").unwrap() + 3..];
                let y = rest.split('"').next().unwrap().parse().unwrap();
                let text = rest[rest.find('>').unwrap() + 1..rest.find("</text>").unwrap()].to_string();
                (x, y, text)
            })
            .collect()
    }

    fn kitchen() -> Vec<(f64, f64, String, bool)> {
        [
            (0.344, 1e-5, "lines", true),
            (0.36, 1.1e-5, "accurate", true),
            (0.35, 1.05e-5, "s64-global", false),
            (0.352, 1.02e-5, "patchconv", false),
            (0.9, 2e-5, "clusters-jitter", false),
            (0.95, 2.1e-5, "clusters", false),
            (10.1, 5e-4, "paper", false),
            (19.94, 1e-3, "s8-px4", true),
            (19.5, 9e-4, "s16-px4", false),
            (0.34, 0.0, "s16-px8", true),
            (0.35, 0.0, "s32-px8", false),
            (2.0, 0.0, "s64-face5", false),
        ]
        .iter()
        .map(|&(x, y, l, f)| (x, y, l.to_string(), f))
        .collect()
    }

    #[test]
    fn labels_of_close_points_do_not_overlap() {
        let points = kitchen();
        let svg = plot_svg("kitchen: frame speed-up against PVS pixel error", "speed-up", "PVS pixel error", &points);
        let labels = label_texts(&svg);
        assert_eq!(labels.len(), points.len());
        let boxes: Vec<Rect> =
            labels.iter().map(|(x, y, t)| Rect::at(*x, y - ASCENT, text_width(t), LABEL_H)).collect();
        for (i, a) in boxes.iter().enumerate() {
            assert!(a.x0 >= M && a.x1 <= W - M && a.y0 >= M && a.y1 <= H - M, "{} outside: {a:?}", labels[i].2);
            for (j, b) in boxes.iter().enumerate().skip(i + 1) {
                assert_eq!(a.overlap(b), 0.0, "{} and {} overlap: {a:?} {b:?}", labels[i].2, labels[j].2);
            }
            // No label covers a point either.
            let cy = |k: usize| -> f64 {
                let at = svg.match_indices("cy=\"").nth(k).unwrap().0 + 4;
                svg[at..].split('"').next().unwrap().parse().unwrap()
            };
            let cx = |k: usize| -> f64 {
                let at = svg.match_indices("cx=\"").nth(k).unwrap().0 + 4;
                svg[at..].split('"').next().unwrap().parse().unwrap()
            };
            for k in 0..points.len() {
                let p = Rect::at(cx(k) - POINT_R, cy(k) - POINT_R, 2.0 * POINT_R, 2.0 * POINT_R);
                assert!(a.overlap(&p) < 1.0, "{} covers point {k}", labels[i].2);
            }
        }
        // The speed-up axis reads in round numbers; same input, same bytes.
        for t in ["0", "5", "10", "15", "20"] {
            assert!(svg.contains(&format!("text-anchor=\"middle\">{t}</text>")), "{t}");
        }
        assert!(!svg.contains("10.142"));
        assert_eq!(
            svg,
            plot_svg("kitchen: frame speed-up against PVS pixel error", "speed-up", "PVS pixel error", &points)
        );
    }

    #[test]
    fn a_crowd_that_cannot_fit_is_still_drawn_whole() {
        let points: Vec<_> = (0..40).map(|i| (1.0, 1e-3, format!("density-{i}"), i % 2 == 0)).collect();
        let svg = plot_svg("t", "x", "y", &points);
        assert_eq!(label_texts(&svg).len(), 40);
        assert!(svg.contains("stroke-width=\"0.75\""), "far labels get leader lines");
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn text_is_escaped() {
        let svg = plot_svg("a & b <c>", "x \"q\"", "y<1", &[(1.0, 0.5, "<b>&co\"".to_string(), false)]);
        assert!(svg.contains("a &amp; b &lt;c&gt;") && svg.contains("x &quot;q&quot;") && svg.contains("y&lt;1"));
        assert!(svg.contains(">&lt;b&gt;&amp;co&quot;</text>"), "{svg}");
        assert!(!svg.contains("<b>") && !svg.contains("&co\""));
    }

    #[test]
    fn non_finite_points_are_left_out() {
        let p = |x: f64, y: f64| (x, y, "p".to_string(), true);
        let svg = plot_svg(
            "t",
            "x",
            "y",
            &[p(f64::NAN, 1e-3), p(1.0, f64::NAN), p(f64::INFINITY, 1e-3), p(2.0, 1e-3), p(3.0, 2e-3)],
        );
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        assert_eq!(svg.matches("<circle").count(), 2);
        // Nothing finite at all, or nothing: still a plot.
        for pts in [vec![p(f64::NAN, f64::NAN)], vec![]] {
            let svg = plot_svg("t", "x", "y", &pts);
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>") && !svg.contains("NaN"));
        }
    }

    #[test]
    fn degenerate_plots_have_finite_coordinates() {
        let p = |x: f64, y: f64| (x, y, "p".to_string(), false);
        for pts in [
            vec![p(5.0, 1e-3)],
            vec![p(0.0, 0.0), p(0.0, 0.0)],
            vec![p(-3.0, 1e-4), p(-1.0, 2e-4)],
            vec![p(1e300, 1e-300), p(-f64::MAX, f64::MAX)],
            vec![p(1e-12, 5e-324), p(2e-12, 1.0)],
        ] {
            let svg = plot_svg("t", "x", "y", &pts);
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
            for num in svg.split('"').filter(|t| t.starts_with(|c: char| c.is_ascii_digit() || c == '-')) {
                if let Ok(v) = num.parse::<f64>() {
                    assert!(v.is_finite() && v.abs() < 1e5, "{num} in {svg}");
                }
            }
        }
    }

    #[test]
    fn error_axis_is_logarithmic_with_zero_on_a_floor() {
        let point = |y: f64| (1.0, y, String::new(), false);
        let svg = plot_svg("t", "x", "y", &[point(1e-3), point(2e-3), point(1e-1), point(0.0)]);
        let cy = |k: usize| -> f64 {
            let at = svg.match_indices("cy=\"").nth(k).unwrap().0 + 4;
            svg[at..].split('"').next().unwrap().parse().unwrap()
        };
        // Decades from the floor 1e-4 to 1e-1 over the 300 px plot height: 100 px each, so
        // 1e-3 and 2e-3 stand log10(2) · 100 ≈ 30 px apart instead of being squeezed together.
        assert!((cy(0) - cy(1) - 30.1).abs() < 1.0, "{} {}", cy(0), cy(1));
        // Zero sits on the floor (the axis at y = 360), labelled 0; decades are labelled 1e-k.
        assert!((cy(3) - 360.0).abs() < 0.1, "{svg}");
        assert_eq!(ytick_labels(&svg).iter().map(|l| l.1.as_str()).collect::<Vec<_>>(), ["0", "1e-3", "1e-2", "1e-1"]);
        // An error of 1 is labelled "1".
        let svg = plot_svg("t", "x", "y", &[point(0.5), point(0.2)]);
        assert_eq!(ytick_labels(&svg).last().unwrap().1, "1");
    }

    /// (y, text) of every y-axis label, bottom first.
    fn ytick_labels(svg: &str) -> Vec<(f64, String)> {
        svg.match_indices("<text class=\"ytick\"")
            .map(|(at, _)| {
                let rest = &svg[at..];
                let rest = &rest[rest.find("y=\"").unwrap() + 3..];
                let y = rest.split('"').next().unwrap().parse().unwrap();
                (y, rest[rest.find('>').unwrap() + 1..rest.find("</text>").unwrap()].to_string())
            })
            .collect()
    }

    #[test]
    fn many_decades_are_labelled_sparsely_enough_not_to_collide() {
        let point = |y: f64| (1.0, y, String::new(), false);
        for ys in [vec![1e-30, 1.0], vec![1e-300, 0.5], vec![1e-12, 1e-2, 0.0], vec![5e-324, f64::MAX]] {
            let svg = plot_svg("t", "x", "y", &ys.iter().map(|&y| point(y)).collect::<Vec<_>>());
            let labels = ytick_labels(&svg);
            assert!(labels.len() >= 2 && labels[0].1 == "0", "{labels:?}");
            for w in labels.windows(2) {
                assert!(w[0].0 - w[1].0 >= Y_LABEL_PITCH - 0.2, "{w:?}");
            }
            // Labels are whole decades, increasing upwards.
            let exps: Vec<i32> =
                labels[1..].iter().map(|l| if l.1 == "1" { 0 } else { l.1[2..].parse().unwrap() }).collect();
            assert!(exps.windows(2).all(|w| w[0] < w[1]), "{labels:?}");
        }
    }
}
