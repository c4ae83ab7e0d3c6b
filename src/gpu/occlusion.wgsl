// Two-phase hierarchical-Z occlusion culling of clusters and their triangles (docs/METHOD.md §5,
// "Occlusion").
//
// Per level of a frame: phase 1 draws the triangles of each candidate that were shown last
// frame; the depth they leave is reduced into a pyramid (each texel the farthest depth of the
// pixels it covers: reversed Z, so the smallest value); phase 2 tests every candidate's box
// against the pyramid, then each triangle of a box that passes, records the shown triangles for
// the next frame and draws those phase 1 did not. Drawn triangles are compacted into one index
// list per path in candidate order (a prefix sum, no atomics on the order), so a frame is the
// same for the same history.

struct Step {
    // The frame's size in pixels (the pyramid's level 0).
    width: u32,
    height: u32,
    // `pyramid_down`: the level it writes.
    level: u32,
    // Candidates at this level, and the phase (1: last frame's visible, 2: the rest).
    count: u32,
    phase: u32,
    // u32 offsets into `work`: candidates (cluster | segment << 24), offsets (count + 1),
    // segments (start, end, path, history slot).
    candidates_at: u32,
    offsets_at: u32,
    segments_at: u32,
    segment_count: u32,
    // u32 offsets into `history` of last frame's bits and this frame's; words per slot.
    history_read: u32,
    history_write: u32,
    history_words: u32,
    // The first index of this phase's region of `out_indices`, and its first draw record.
    out_base: u32,
    records_at: u32,
    // A deliberate fault for verification tests: every test fails (nothing new is drawn).
    fault: u32,
    // u32 offset into `work` of this phase's triangle masks (MASK_WORDS a candidate): the
    // triangles it draws.
    masks_at: u32,
    // u32 offsets into `history` of last frame's triangle masks and this frame's; words per slot
    // (MASK_WORDS a cluster). A mask is read only where its cluster's bit is set.
    masks_read: u32,
    masks_write: u32,
    mask_words: u32,
    // Whether phase 2 tests each triangle's depth too (not only whether it covers a pixel centre).
    triangle_depth: u32,
    // Where the level has one path (`segment_count` 1), its clip transform and scissor: every
    // lane reads them here, at once, not lane by lane from its block in `draws`.
    path_clip: mat4x4<f32>,
    path_scissor: vec4<u32>,
    _pad: array<vec4<u32>, 6>,
};

struct Cluster {
    lo: vec3<f32>,
    first_index: u32,
    hi: vec3<f32>,
    index_count: u32,
    // A corner word q stands for lo + q * step, true to within radius per axis.
    step: vec3<f32>,
    polygons: u32,
    radius: vec3<f32>,
    _pad: u32,
};

// `Draw`: draw.wgsl, prepended.

// Texels per axis the test reads at most (SPAN² loads): finer levels cull more.
const SPAN: u32 = 8u;

// Pixels of guard band around a box's projection.
const GUARD: f32 = 0.0625;

// A draw record: DrawIndexedIndirectArgs (5 words, the triangles that may cover a pixel centre),
// then the polygons, clusters and triangles of the clusters drawn, and the triangles phase 2
// tested one by one (those of the boxes that passed).
const RECORD_WORDS: u32 = 9u;

@group(0) @binding(0) var<uniform> step: Step;
@group(0) @binding(1) var<storage, read_write> pyramid: array<f32>;
@group(0) @binding(2) var depth: texture_2d<f32>;
@group(0) @binding(3) var<storage, read> clusters: array<Cluster>;
@group(0) @binding(4) var<storage, read> draws: array<Draw>;
@group(0) @binding(5) var<storage, read_write> work: array<u32>;
@group(0) @binding(6) var<storage, read_write> history: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> records: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read> indices: array<u32>;
@group(0) @binding(9) var<storage, read_write> out_indices: array<u32>;
// One texel per triangle: its corners quantised in the cluster's box (11, 11, 10 bits a word;
// `corners.rs`), triangle t (at index 3t) at (t % CORNER_ROW, t / CORNER_ROW). A CPU driver loads
// a storage buffer lane by lane but fetches texels with one gather, so the per-triangle check
// reads one texel, not 3 indices and 9 coordinates.
@group(0) @binding(10) var corners: texture_2d<u32>;
const CORNER_ROW_BITS: u32 = 12u;

fn corners_of(triangle: u32) -> vec4<u32> {
    return textureLoad(corners, vec2<u32>(triangle & ((1u << CORNER_ROW_BITS) - 1u), triangle >> CORNER_ROW_BITS), 0);
}

fn level_size(k: u32) -> vec2<u32> {
    let round = (1u << k) - 1u;
    return vec2<u32>((step.width + round) >> k, (step.height + round) >> k);
}

fn level_offset(k: u32) -> u32 {
    var offset = 0u;
    for (var j = 0u; j < k; j++) {
        let s = level_size(j);
        offset += s.x * s.y;
    }
    return offset;
}

@compute @workgroup_size(8, 8)
fn pyramid_base(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= step.width || id.y >= step.height) {
        return;
    }
    pyramid[id.y * step.width + id.x] = textureLoad(depth, vec2<i32>(id.xy), 0).x;
}

@compute @workgroup_size(8, 8)
fn pyramid_down(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = level_size(step.level);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let below = level_size(step.level - 1u);
    let src = level_offset(step.level - 1u);
    // Clamped at an odd edge: the texel then covers its one or two children only.
    let x0 = 2u * id.x;
    let y0 = 2u * id.y;
    let x1 = min(x0 + 1u, below.x - 1u);
    let y1 = min(y0 + 1u, below.y - 1u);
    let a = min(pyramid[src + y0 * below.x + x0], pyramid[src + y0 * below.x + x1]);
    let b = min(pyramid[src + y1 * below.x + x0], pyramid[src + y1 * below.x + x1]);
    pyramid[level_offset(step.level) + id.y * size.x + id.x] = min(a, b);
}

// What the test reads of a path's block.
struct PathView {
    clip_from_world: mat4x4<f32>,
    scissor: vec4<u32>,
};

// The path of segment `seg` (u32 offset into `work`): the step's where the level has one.
fn path_view(seg: u32) -> PathView {
    if (step.segment_count == 1u) {
        return PathView(step.path_clip, step.path_scissor);
    }
    let p = work[seg + 2u];
    return PathView(draws[p].clip_from_world, draws[p].scissor);
}

// Whether any fragment of `c`, drawn by path `d`, can pass the depth test against what the
// pyramid holds: the box's nearest depth (over its corners, where a linear depth's extremes
// are) against the farthest depth of every pixel whose centre the box's projection may hold
// (with a guard band, inside the path's scissor). A box reaching behind the eye is visible.
fn visible(c: Cluster, d: PathView) -> bool {
    if (step.fault != 0u) {
        return false;
    }
    var lo = vec2<f32>(1e30);
    var hi = vec2<f32>(-1e30);
    var nearest = 0.0;
    for (var k = 0u; k < 8u; k++) {
        let corner = select(c.lo, c.hi, vec3<bool>((k & 1u) != 0u, (k & 2u) != 0u, (k & 4u) != 0u));
        let p = d.clip_from_world * vec4<f32>(corner, 1.0);
        if (p.w <= 1e-6) {
            return true;
        }
        let ndc = p.xyz / p.w;
        lo = min(lo, ndc.xy);
        hi = max(hi, ndc.xy);
        nearest = max(nearest, ndc.z);
    }
    // A fragment is a pixel whose centre a triangle covers, and every triangle of the box lies
    // within its projection: only the pixels whose centre lies in it, inside the scissor, can
    // take one — where there are none, the cluster makes no fragment. GUARD covers the rounding
    // of this transform against the vertex shader's, and the snapping.
    let centres = centre_range(pixel_of(vec2<f32>(lo.x, hi.y)) - GUARD, pixel_of(vec2<f32>(hi.x, lo.y)) + GUARD, d.scissor);
    if (!all(centres.xy <= centres.zw)) {
        return false;
    }
    // A fragment passes `Greater` only over a farther stored depth.
    return widened(nearest) >= farthest_over(vec2<u32>(centres.xy), vec2<u32>(centres.zw), SPAN);
}

// The pixel position of a point at `ndc` (x right, y up; pixel rows go down).
fn pixel_of(ndc: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * vec2<f32>(f32(step.width), f32(step.height));
}

// The first (xy) and last (zw) pixel whose centre (i + 0.5) lies in the pixel rectangle [lo, hi],
// clamped to `scissor`; none where first > last on an axis.
fn centre_range(lo: vec2<f32>, hi: vec2<f32>, scissor: vec4<u32>) -> vec4<f32> {
    let s = vec4<f32>(scissor);
    return vec4<f32>(max(ceil(lo - 0.5), s.xy), min(floor(hi - 0.5), s.xy + s.zw - 1.0));
}

// The farthest depth the pyramid holds over pixels p0 to p1 (inclusive), read at the finest
// level where they span at most `span` × `span` texels, all of them.
fn farthest_over(p0: vec2<u32>, p1: vec2<u32>, span: u32) -> f32 {
    var k = 0u;
    while (((p1.x >> k) - (p0.x >> k)) >= span || ((p1.y >> k) - (p0.y >> k)) >= span) {
        k++;
    }
    let t0 = p0 >> vec2<u32>(k);
    let t1 = p1 >> vec2<u32>(k);
    let width = level_size(k).x;
    let base = level_offset(k);
    var farthest = 1e30;
    for (var y = t0.y; y <= t1.y; y++) {
        for (var x = t0.x; x <= t1.x; x++) {
            farthest = min(farthest, pyramid[base + y * width + x]);
        }
    }
    return farthest;
}

// A nearest depth widened by the rounding of the vertex transform against this one (depth
// buffers quantise monotonically).
fn widened(nearest: f32) -> f32 {
    return nearest * (1.0 + 1e-5) + 1e-9;
}

fn flat_id(id: vec3<u32>, groups: vec3<u32>, width: u32) -> u32 {
    return id.x + id.y * groups.x * width;
}

// One invocation per candidate: which of its triangles this phase draws (a mask for the copy),
// and in phase 2 which are shown now (the next frame's history). Phase 1 draws the triangles
// shown last frame; phase 2 tests the candidate's box, then each triangle, against the
// pyramid, and draws the shown ones phase 1 did not. Both phases read the same history, so
// between them they draw every shown triangle whatever it holds: it decides only how much
// phase 1 draws.
@compute @workgroup_size(64)
fn classify(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_id(id, groups, 64u);
    if (i >= step.count) {
        return;
    }
    let packed = work[step.candidates_at + i];
    let c = packed & 0xffffffu;
    let segment = packed >> 24u;
    let seg = step.segments_at + 4u * segment;
    let slot = work[seg + 3u];
    let word = slot * step.history_words + c / 32u;
    let bit = 1u << (c % 32u);
    let seen = (atomicLoad(&history[step.history_read + word]) & bit) != 0u;
    let mask = step.masks_at + MASK_WORDS * i;
    // This cluster's triangle masks in the history (read only where its bit is set).
    let shown_at = slot * step.mask_words + MASK_WORDS * c;
    var count = 0u;
    // Whether this phase counts the cluster among those drawn (once a frame).
    var counted = false;
    if (step.phase == 1u) {
        if (seen) {
            count = drawn_again(step.masks_read + shown_at, mask);
        }
        counted = count > 0u;
    } else {
        // Phase 2 alone reads the cluster and the path's block (a CPU driver loads a storage
        // buffer lane by lane).
        let cluster = clusters[c];
        let d = path_view(seg);
        if (visible(cluster, d)) {
            atomicAdd(&records[(step.records_at + segment) * RECORD_WORDS + 8u], cluster.index_count / 3u);
            let r = test_triangles(cluster, d, seen, step.masks_read + shown_at, step.masks_write + shown_at, word, bit, mask);
            count = r.x;
            counted = count > 0u && r.y == 0u;
        }
    }
    if (counted) {
        let record = (step.records_at + segment) * RECORD_WORDS;
        atomicAdd(&records[record + 5u], clusters[c].polygons);
        atomicAdd(&records[record + 6u], 1u);
        atomicAdd(&records[record + 7u], clusters[c].index_count / 3u);
    }
    work[step.offsets_at + i] = 3u * count;
}

// Phase 2 for a candidate of path `d` whose box passed: tests each triangle of `c`, records the
// shown ones at `history[shown_at]` (this frame's masks; the cluster's `bit` in `word`) and the
// shown ones phase 1 did not draw — not in last frame's mask at `history[last_at]`, read where
// the cluster was `seen` — in the mask at `work[mask]` for the copy. Returns how many it draws,
// and whether phase 1 drew any of the cluster's.
fn test_triangles(c: Cluster, d: PathView, seen: bool, last_at: u32, shown_at: u32, word: u32, bit: u32, mask: u32) -> vec2<u32> {
    let triangles = c.index_count / 3u;
    let m = d.clip_from_world;
    let spread = corner_spread(c, m);
    var shown: array<u32, MASK_WORDS>;
    var any_shown = false;
    var count = 0u;
    var drawn_before = 0u;
    for (var w = 0u; w < MASK_WORDS; w++) {
        let last = select(0u, atomicLoad(&history[last_at + w]), seen);
        var now = 0u;
        for (var b = 0u; b < 32u && 32u * w + b < triangles; b++) {
            let t = corners_of(c.first_index / 3u + 32u * w + b);
            let r = triangle_test(clip_of(t.x, c, m), clip_of(t.y, c, m), clip_of(t.z, c, m), spread, d.scissor, step.triangle_depth != 0u);
            now |= select(0u, 1u << b, r == SHOWN);
        }
        // Phase 1 drew every triangle shown last frame.
        drawn_before |= last;
        let draw = now & ~last;
        count += countOneBits(draw);
        shown[w] = now;
        any_shown = any_shown || now != 0u;
        work[mask + w] = draw;
    }
    if (any_shown) {
        // Paths sharing a slot share its masks: the first stores, the others add theirs (a race
        // between them only loses bits, which phase 2 then draws).
        let first = (atomicOr(&history[step.history_write + word], bit) & bit) == 0u;
        for (var w = 0u; w < MASK_WORDS; w++) {
            if (first) {
                atomicStore(&history[shown_at + w], shown[w]);
            } else {
                atomicOr(&history[shown_at + w], shown[w]);
            }
        }
    }
    return vec2<u32>(count, select(0u, 1u, drawn_before != 0u));
}

var<workgroup> sums: array<u32, 256>;

// The exclusive prefix sum of the kept index counts (one workgroup: a frame's candidates are
// tens of thousands at most), then each path's draw arguments.
@compute @workgroup_size(256)
fn scan(@builtin(local_invocation_index) t: u32) {
    let n = step.count;
    let per = (n + 255u) / 256u;
    let begin = min(t * per, n);
    let end = min(begin + per, n);
    var own = 0u;
    for (var i = begin; i < end; i++) {
        own += work[step.offsets_at + i];
    }
    sums[t] = own;
    workgroupBarrier();
    for (var d = 1u; d < 256u; d <<= 1u) {
        var add = 0u;
        if (t >= d) {
            add = sums[t - d];
        }
        workgroupBarrier();
        sums[t] += add;
        workgroupBarrier();
    }
    var run = sums[t] - own;
    for (var i = begin; i < end; i++) {
        let count = work[step.offsets_at + i];
        work[step.offsets_at + i] = run;
        run += count;
    }
    if (t == 255u) {
        work[step.offsets_at + n] = sums[255];
    }
    storageBarrier();
    workgroupBarrier();
    for (var g = t; g < step.segment_count; g += 256u) {
        let seg = step.segments_at + 4u * g;
        let first = work[step.offsets_at + work[seg]];
        let last = work[step.offsets_at + work[seg + 1u]];
        let record = (step.records_at + g) * RECORD_WORDS;
        atomicStore(&records[record], last - first);
        atomicStore(&records[record + 1u], 1u);
        atomicStore(&records[record + 2u], step.out_base + first);
        atomicStore(&records[record + 3u], 0u);
        atomicStore(&records[record + 4u], 0u);
    }
}

// The box in pixels (min x, min y, max x, max y) of every point whose clip-space x, y and w lie
// within `spread` of `c`'s (w above zero throughout): x / w is extreme at the interval ends.
fn pixel_box(c: vec4<f32>, spread: vec3<f32>) -> vec4<f32> {
    let x = vec2<f32>(c.x - spread.x, c.x + spread.x);
    let y = vec2<f32>(c.y - spread.y, c.y + spread.y);
    let w = vec2<f32>(c.w - spread.z, c.w + spread.z);
    let nx = vec2<f32>(x.x / select(w.x, w.y, x.x >= 0.0), x.y / select(w.y, w.x, x.y >= 0.0));
    let ny = vec2<f32>(y.x / select(w.x, w.y, y.x >= 0.0), y.y / select(w.y, w.x, y.y >= 0.0));
    return vec4<f32>(pixel_of(vec2<f32>(nx.x, ny.y)), pixel_of(vec2<f32>(nx.y, ny.x)));
}

// What a triangle whose corners lie within `spread` (clip-space x, y, w; z in its fourth
// component) of a, b, c makes inside `scissor`: COVERS_NONE where it covers no pixel centre
// (rasterisation samples pixel centres: a triangle whose box holds none makes no fragment),
// HIDDEN where, with `occlusion`, the pyramid holds something nearer over every pixel whose
// centre it may cover, else SHOWN. A corner that may reach the eye plane makes it SHOWN (it is
// clipped, not projected). SAMPLE_GUARD covers the rasteriser's vertex snapping (sub-pixel
// precision of 8 bits or finer).
fn triangle_test(a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, spread: vec4<f32>, scissor: vec4<u32>, occlusion: bool) -> u32 {
    if (min(a.w, min(b.w, c.w)) - spread.z <= 1e-6) {
        return SHOWN;
    }
    let pa = pixel_box(a, spread.xyz);
    let pb = pixel_box(b, spread.xyz);
    let pc = pixel_box(c, spread.xyz);
    let centres = centre_range(min(pa.xy, min(pb.xy, pc.xy)) - SAMPLE_GUARD, max(pa.zw, max(pb.zw, pc.zw)) + SAMPLE_GUARD, scissor);
    let first = centres.xy;
    let last = centres.zw;
    if (!all(first <= last)) {
        return COVERS_NONE;
    }
    // A fragment's depth interpolates the corners' (reversed Z: the nearest is the largest).
    var nearest = 0.0;
    if (occlusion) {
        nearest = widened(max(nearest_depth(a, spread), max(nearest_depth(b, spread), nearest_depth(c, spread))));
    }
    let extent = last - first + 1.0;
    if (extent.x * extent.y <= EXACT_CENTRES) {
        // A few pixel centres (the kitchen's triangles are mostly smaller than a pixel): each is
        // tested against the triangle, and the pyramid read at the ones it may hold. A corner
        // lies within r of its box's centre per axis: its box, the snapping, the rounding.
        let r = max(max(max(pa.z - pa.x, pa.w - pa.y), max(pb.z - pb.x, pb.w - pb.y)), max(pc.z - pc.x, pc.w - pc.y))
            * 0.5 + SNAP + 1.0 / 1024.0;
        let ca = (pa.xy + pa.zw) * 0.5;
        let cb = (pb.xy + pb.zw) * 0.5;
        let cc = (pc.xy + pc.zw) * 0.5;
        var held = false;
        var farthest = 1e30;
        for (var y = u32(first.y); y <= u32(last.y); y++) {
            for (var x = u32(first.x); x <= u32(last.x); x++) {
                if (may_hold(vec2<f32>(f32(x), f32(y)) + 0.5, ca, cb, cc, r)) {
                    held = true;
                    if (occlusion) {
                        farthest = min(farthest, pyramid[y * step.width + x]);
                    }
                }
            }
        }
        if (!held) {
            return COVERS_NONE;
        }
        return select(HIDDEN, SHOWN, !occlusion || nearest >= farthest);
    }
    if (!occlusion) {
        return SHOWN;
    }
    return select(HIDDEN, SHOWN, nearest >= farthest_over(vec2<u32>(first), vec2<u32>(last), TRIANGLE_SPAN));
}

// Whether the pixel centre `s` may lie inside the triangle a, b, c (screen positions, each known
// to within r per axis), whichever its winding: every edge function within its error bound of
// the same sign (the bound of a cross product's change when both edge ends move by r at most:
// 2r|s - u|₁ + r|v - u|₁ + 4r²). Inclusive, so no fill rule drops a sample it holds.
fn may_hold(s: vec2<f32>, a: vec2<f32>, b: vec2<f32>, c: vec2<f32>, r: f32) -> bool {
    let e = vec3<f32>(edge(a, b, s), edge(b, c, s), edge(c, a, s));
    let bound = vec3<f32>(edge_bound(a, b, s, r), edge_bound(b, c, s, r), edge_bound(c, a, s, r));
    return all(e >= -bound) || all(e <= bound);
}

fn edge(u: vec2<f32>, v: vec2<f32>, s: vec2<f32>) -> f32 {
    let d = v - u;
    let q = s - u;
    return d.x * q.y - d.y * q.x;
}

fn edge_bound(u: vec2<f32>, v: vec2<f32>, s: vec2<f32>, r: f32) -> f32 {
    let d = v - u;
    let q = s - u;
    return r * (2.0 * (abs(q.x) + abs(q.y)) + abs(d.x) + abs(d.y) + 4.0 * r);
}

const COVERS_NONE: u32 = 0u;
const HIDDEN: u32 = 1u;
const SHOWN: u32 = 2u;

// Pixel centres the per-triangle test tests one by one at most.
const EXACT_CENTRES: f32 = 4.0;

// Texels per axis the per-triangle test reads at most (TRIANGLE_SPAN² loads).
const TRIANGLE_SPAN: u32 = 2u;

// The largest z / w of a point whose clip-space z and w lie within `spread`'s w and z of `p`'s
// (w above zero throughout).
fn nearest_depth(p: vec4<f32>, spread: vec4<f32>) -> f32 {
    let z = p.z + spread.w;
    return z / select(p.w + spread.z, p.w - spread.z, z >= 0.0);
}

// How far a corner's clip-space x, y, w (and z, fourth) move within its cluster's quantisation
// radius (linear).
fn corner_spread(c: Cluster, m: mat4x4<f32>) -> vec4<f32> {
    return abs(vec4<f32>(m[0].xyw, m[0].z)) * c.radius.x + abs(vec4<f32>(m[1].xyw, m[1].z)) * c.radius.y
        + abs(vec4<f32>(m[2].xyw, m[2].z)) * c.radius.z;
}

const SAMPLE_GUARD: f32 = 0.015625;

// How far the rasteriser's snapping moves a corner at most: half a step of 8 sub-pixel bits.
const SNAP: f32 = 1.0 / 512.0;

// The clip-space position of the corner a word names.
fn clip_of(word: u32, c: Cluster, clip_from_world: mat4x4<f32>) -> vec4<f32> {
    let q = vec3<f32>(f32(word & 0x7ffu), f32((word >> 11u) & 0x7ffu), f32(word >> 22u));
    return clip_from_world * vec4<f32>(c.lo + q * c.step, 1.0);
}

// Triangles a candidate's mask records: the test's clusters hold at most 32 × MASK_WORDS
// (`occlusion/mod.rs` cuts larger chunks into runs).
const MASK_WORDS: u32 = 4u;

// Phase 1: the triangles shown last frame (the mask at `history[last]`, whose bits phase 2 sets
// for a cluster's own triangles only), recorded in the mask at `work[mask]` for the copy,
// untested: they covered a pixel centre last frame (testing them again measured no faster; the
// rasteriser clips the few a moving camera takes off screen).
fn drawn_again(last: u32, mask: u32) -> u32 {
    var n = 0u;
    for (var w = 0u; w < MASK_WORDS; w++) {
        let bits = atomicLoad(&history[last + w]);
        work[mask + w] = bits;
        n += countOneBits(bits);
    }
    return n;
}

// One invocation per candidate: its kept triangles that may cover a pixel centre (by the mask
// `classify` left), in order, into the path's list. A CPU driver runs a workgroup per candidate
// far slower than a loop per invocation.
@compute @workgroup_size(64)
fn copy(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_id(id, groups, 64u);
    if (i >= step.count) {
        return;
    }
    let begin = work[step.offsets_at + i];
    let count = work[step.offsets_at + i + 1u] - begin;
    if (count == 0u) {
        return;
    }
    // A CPU driver loads a storage buffer lane by lane: the one field the copy needs.
    let first_index = clusters[work[step.candidates_at + i] & 0xffffffu].first_index;
    // The set bits alone, lowest first: a cluster draws few of its triangles.
    var out = step.out_base + begin;
    for (var w = 0u; w < MASK_WORDS; w++) {
        var bits = work[step.masks_at + MASK_WORDS * i + w];
        while (bits != 0u) {
            let at = first_index + 3u * (32u * w + firstTrailingBit(bits));
            bits &= bits - 1u;
            out_indices[out] = indices[at];
            out_indices[out + 1u] = indices[at + 1u];
            out_indices[out + 2u] = indices[at + 2u];
            out += 3u;
        }
    }
}
