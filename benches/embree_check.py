#!/usr/bin/env python3
"""An independent check of the ground truth: the tracer's frame ID layers against Embree's.

For every scene (default: every `scenes/*/scene.toml`), every named view and each depth, the
tracer's own ID layers (written by `examples/dump_rays.rs layers`, which also writes the
tracer's primary rays, the BVH's triangles with their polygon ids and the mirrors' planes)
are compared with layers that this script builds with Embree (PyPI `embreex`, robust mode) on
the same primary rays, with the reflection done here, independently, in numpy float64
(docs/CONVENTIONS.md, "Reflected ray"):

- a hit on a mirror's polygon from its front side (dir·N < 0) reflects: the hit point is
  recomputed in f64 on the hit triangle, the direction is d − 2(d·N)N, the reflected ray
  ignores that mirror's polygons (an Embree scene without them) and starts where it lies
  beyond the mirror plane by `mirror_clip_epsilon`;
- anything else ends the path; later layers are 0; the background is 0.

Each pixel and layer whose ids differ is classified (the tolerances come from the scene's
`tolerances.toml`, through the crate):

- `tie`: the pixel's ray of that layer (Embree's path, f64) meets both polygons — Möller–Trumbore
  in f64 on their fan triangles, with the convention's 1e-6 barycentric slack — at the same
  distance within the relative `tie_epsilon`;
- `edge`: an Embree path through a film point within `edge_delta_px` of the pixel centre (8
  directions at δ and 8 at δ/2; the rays come from the crate's camera, `dump_rays rays`) shows
  the tracer's ids up to that layer;
- `real`: everything else.

A deeper differing layer inherits its pixel's first differing layer's class unless it is an
edge on its own (as `compare::classify` does). Prints one JSON line per scene/view/depth and a
total; exits 1 if any `real` pixel is found, listing the worst ones with both ids.

Needs `pip install embreex==4.4.0.post1 numpy==2.2.6` (`.ci/run` installs them in a venv).
Usage:
    python3 benches/embree_check.py [--size WxH] [--depths 1,2,3] [--size-for NAME=WxH ...]
                                    [--release] [--json OUT] [MANIFEST ...]
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

ROOT = pathlib.Path(__file__).resolve().parent.parent
RING = 8
WORST = 20


def build_example(release):
    """Builds examples/dump_rays.rs and returns its executable (cargo reuses `cargo test`'s build)."""
    cmd = ["cargo", "build", "-q", "--example", "dump_rays", "--message-format=json"] + (["--release"] if release else [])
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "dump_rays" and msg.get("executable"):
            return msg["executable"]
    sys.exit("embree_check: cargo did not report the dump_rays executable")


class EmbreeTracer:
    """The scene's triangles in Embree, one scene per excluded mirror, and the path rule."""

    def __init__(self, folder, header):
        self.tris = np.fromfile(folder / "tris.f32", dtype="<f4").reshape(-1, 3, 3)
        self.tri_polygon = np.fromfile(folder / "tri_polygon.u32", dtype="<u4")
        assert len(self.tris) == len(self.tri_polygon) == header["triangles"]
        self.tris64 = self.tris.astype(np.float64)
        n = header["polygons"]
        # Triangles are in polygon order: polygon p owns tris[first[p]:first[p + 1]].
        self.first = np.searchsorted(self.tri_polygon, np.arange(n + 2)).astype(np.int64)
        self.mirror_of = np.full(n + 1, -1, dtype=np.int64)
        self.planes = []
        for m, mirror in enumerate(header["mirrors"]):
            self.mirror_of[np.asarray(mirror["polygon_ids"], dtype=np.int64)] = m
            self.planes.append((np.asarray(mirror["point"], np.float64), np.asarray(mirror["normal"], np.float64)))
        self.eps = float(header["mirror_clip_epsilon"])
        self.slack = float(header["edge_slack"])
        self.scenes = {}
        self.tri_mirror = self.mirror_of[self.tri_polygon]

    def scene(self, skip):
        """(Embree scene, its triangle → global triangle index) without mirror `skip` (-1: none)."""
        if skip not in self.scenes:
            keep = np.nonzero(self.tri_mirror != skip)[0] if skip >= 0 else np.arange(len(self.tris))
            s = rtcs.EmbreeScene(robust=True)
            TriangleMesh(s, np.ascontiguousarray(self.tris[keep]))
            self.scenes[skip] = (s, keep)
        return self.scenes[skip]

    def closest(self, origin, direction, tmin, skip):
        """Nearest hit at t ≥ tmin (Embree, f32, the origin moved to tmin in f64): triangle or -1."""
        start = origin + direction * tmin[:, None]
        out = np.full(len(origin), -1, dtype=np.int64)
        for m in np.unique(skip):
            sel = np.nonzero(skip == m)[0]
            s, keep = self.scene(int(m))
            prim = s.run(np.ascontiguousarray(start[sel], dtype=np.float32),
                         np.ascontiguousarray(direction[sel], dtype=np.float32)).astype(np.int64)
            out[sel] = np.where(prim >= 0, keep[np.maximum(prim, 0)], -1)
        return out

    def paths(self, origin, direction, tmin, depth):
        """Embree's ID layers 0..depth for rays (origin, direction, tmin), and each layer's ray
        (origin, direction, tmin, excluded mirror) in f64 for the tie test."""
        n = len(origin)
        ids = np.zeros((depth + 1, n), dtype=np.uint32)
        rays = []
        o, d, t0 = origin.astype(np.float64), direction.astype(np.float64), tmin.astype(np.float64)
        skip = np.full(n, -1, dtype=np.int64)
        alive = np.arange(n)
        for k in range(depth + 1):
            rays.append((o.copy(), d.copy(), t0.copy(), skip.copy(), alive.copy()))
            if len(alive) == 0:
                break
            tri = self.closest(o, d, t0, skip)
            hit = tri >= 0
            poly = np.where(hit, self.tri_polygon[np.maximum(tri, 0)], 0)
            ids[k, alive] = poly
            m = np.where(hit, self.mirror_of[poly], -1)
            normal = np.zeros_like(d)
            point = np.zeros_like(d)
            for j, (p0, nrm) in enumerate(self.planes):
                normal[m == j] = nrm
                point[m == j] = p0
            towards = np.einsum("ij,ij->i", d, normal)
            front = (m >= 0) & (towards < 0.0)
            if k == depth or not front.any():
                break
            sel = np.nonzero(front)[0]
            t = self.triangle_t(o[sel], d[sel], tri[sel])
            p = o[sel] + d[sel] * t[:, None]
            nn = normal[sel]
            r = d[sel] - 2.0 * towards[sel, None] * nn
            below = np.einsum("ij,ij->i", p - point[sel], nn)
            o, d = p, r
            t0 = np.maximum((self.eps - below) / np.einsum("ij,ij->i", r, nn), 0.0)
            skip = m[sel]
            alive = alive[sel]
        return ids, rays

    def triangle_t(self, o, d, tri):
        """t of rays o + t·d on the planes of triangles `tri`, in f64."""
        v = self.tris64[tri]
        nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return np.einsum("ij,ij->i", v[:, 0] - o, nrm) / np.einsum("ij,ij->i", d, nrm)

    def polygon_t(self, poly, o, d, tmin, skip):
        """Nearest t ≥ tmin at which the ray meets polygon `poly` (f64 Möller–Trumbore with the
        convention's barycentric slack), or None: background, hidden, or the excluded mirror."""
        if poly == 0 or (skip >= 0 and self.mirror_of[poly] == skip):
            return None
        v = self.tris64[self.first[poly]:self.first[poly + 1]]
        if len(v) == 0:
            return None
        e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = o - v[:, 0]
            u = np.einsum("ij,ij->i", s, pv) / det
            q = np.cross(s, e1)
            w = (q @ d) / det
            t = np.einsum("ij,ij->i", e2, q) / det
        ok = (det != 0) & (u >= -self.slack) & (w >= -self.slack) & (u + w <= 1 + self.slack) & (t >= tmin)
        return float(t[ok].min()) if ok.any() else None


def film_rays(exe, folder, camera_json, points):
    """The crate's camera rays through film points (pixel units): origin, direction, tmin."""
    f = folder / "film.f64"
    np.ascontiguousarray(points, dtype="<f8").tofile(f)
    subprocess.run([exe, "rays", str(camera_json), str(f), str(folder / "film.f32")], check=True)
    r = np.fromfile(folder / "film.f32", dtype="<f4").reshape(-1, 7)
    return r[:, :3], r[:, 3:6], r[:, 6]


def check_view(exe, folder, header, view, tracer, depths, fault=None):
    w, h = header["width"], header["height"]
    n = w * h
    vdir = folder / view["dir"]
    rays = np.fromfile(vdir / "rays.f32", dtype="<f4").reshape(n, 7)
    dmax = max(depths)
    emb, emb_rays = tracer.paths(rays[:, :3], rays[:, 3:6], rays[:, 6], dmax)
    ours = {d: np.fromfile(vdir / f"ids_d{d}.u32", dtype="<u4").reshape(d + 1, n) for d in depths}
    if fault == "shift":
        # Self-test: the tracer's layer 1 one pixel to the right (every mirror's image moved by
        # hundreds of δ) must come out as `real`.
        for d in depths:
            ours[d][1] = np.roll(ours[d][1].reshape(h, w), 1, axis=1).reshape(n)
    differ = np.zeros(n, dtype=bool)
    for d in depths:
        differ |= (ours[d] != emb[: d + 1]).any(axis=0)
    pix = np.nonzero(differ)[0]
    # Embree's paths through the rings around each differing pixel centre.
    delta = float(header["edge_delta_px"])
    offs = [(r * np.cos(2 * np.pi * j / RING), r * np.sin(2 * np.pi * j / RING)) for r in (delta, 0.5 * delta) for j in range(RING)]
    ring = None
    if len(pix):
        px, py = (pix % w).astype(np.float64) + 0.5, (pix // w).astype(np.float64) + 0.5
        pts = np.stack([np.stack([px + dx, py + dy], axis=1) for dx, dy in offs], axis=1).reshape(-1, 2)
        o, dd, tm = film_rays(exe, vdir, vdir / "camera.json", pts)
        ring = tracer.paths(o, dd, tm, dmax)[0].reshape(dmax + 1, len(pix), len(offs))
    where = {int(p): i for i, p in enumerate(pix)}
    # Layer rays of the centre path, per layer: index of each pixel among that layer's live rays.
    live_index = []
    for (_, _, _, _, alive) in emb_rays:
        idx = np.full(n, -1, dtype=np.int64)
        idx[alive] = np.arange(len(alive))
        live_index.append(idx)
    eps_tie = float(header["tie_epsilon"])

    def tie(p, k, a, b):
        if k >= len(emb_rays) or live_index[k][p] < 0:
            return False, None, None
        o, d, tm, sk, _ = emb_rays[k]
        i = live_index[k][p]
        ta = tracer.polygon_t(int(a), o[i], d[i], tm[i], sk[i])
        tb = tracer.polygon_t(int(b), o[i], d[i], tm[i], sk[i])
        if ta is None or tb is None:
            return False, ta, tb
        return abs(ta - tb) <= eps_tie * max(ta, tb), ta, tb

    results = []
    for d in depths:
        layers = [{"layer": k, "differ": 0, "tie": 0, "edge": 0, "real": 0} for k in range(d + 1)]
        worst, listed = [], []
        for p in pix:
            t_ids, e_ids = ours[d][:, p], emb[: d + 1, p]
            diff = np.nonzero(t_ids != e_ids)[0]
            if len(diff) == 0:
                continue
            r = ring[:, where[int(p)], :]

            def is_edge(k):
                return bool((r[: k + 1, :] == t_ids[: k + 1, None]).all(axis=0).any())

            k0 = int(diff[0])
            is_tie, ta, tb = tie(p, k0, t_ids[k0], e_ids[k0])
            first = "tie" if is_tie else "edge" if is_edge(k0) else "real"
            for k in diff:
                k = int(k)
                cls = first if k == k0 or not is_edge(k) else "edge"
                layers[k]["differ"] += 1
                layers[k][cls] += 1
                entry = {"x": int(p % w), "y": int(p // w), "layer": k, "class": cls, "tracer": int(t_ids[k]),
                         "embree": int(e_ids[k]), "first_layer": k0, "first_t_tracer": ta, "first_t_embree": tb}
                listed.append(entry)
                if cls == "real":
                    worst.append(entry)
        tot = {c: sum(l[c] for l in layers) for c in ("differ", "tie", "edge", "real")}
        results.append({"view": view["name"], "depth": d, "pixels": n, "layers": d + 1, "pixel_layers": n * (d + 1),
                        # Pixels where the tracer sees something, per layer: reflections are exercised.
                        "seen_by_layer": [int((ours[d][k] != 0).sum()) for k in range(d + 1)],
                        **tot, "per_layer": layers, "worst_real": worst[:WORST], "differing": listed})
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("manifests", nargs="*", help="scene manifests (default: every scenes/*/scene.toml)")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--size-for", action="append", default=[], metavar="NAME=WxH",
                    help="another size for the scene in folder NAME (e.g. kitchen=160x120)")
    ap.add_argument("--depths", default="1,2,3")
    ap.add_argument("--release", action="store_true", help="build the example in the release profile")
    ap.add_argument("--json", help="write every summary (and every differing pixel) to this file")
    ap.add_argument("--fault", choices=["shift"],
                    help="self-test: corrupt the tracer's layers (shift: layer 1 one pixel right); the check must then fail")
    args = ap.parse_args()
    depths = [int(x) for x in args.depths.split(",")]
    sizes = dict(s.split("=", 1) for s in args.size_for)
    manifests = [pathlib.Path(m).resolve() for m in args.manifests] or sorted((ROOT / "scenes").glob("*/scene.toml"))
    t_start = time.perf_counter()
    exe = build_example(args.release)
    print(json.dumps({"build_seconds": round(time.perf_counter() - t_start, 1)}), flush=True)
    all_results = []
    total = {"pixel_layers": 0, "differ": 0, "tie": 0, "edge": 0, "real": 0}
    for manifest in manifests:
        name = manifest.parent.name
        size = sizes.get(name, args.size)
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="embree-check-") as tmp:
            folder = pathlib.Path(tmp)
            subprocess.run([exe, "layers", str(manifest), size, ",".join(map(str, depths)), str(folder)], check=True)
            header = json.loads((folder / "scene.json").read_text())
            t1 = time.perf_counter()
            tracer = EmbreeTracer(folder, header)
            for view in header["views"]:
                for res in check_view(exe, folder, header, view, tracer, depths, args.fault):
                    res = {"scene": name, "size": size, **res}
                    all_results.append(res)
                    for c in total:
                        total[c] += res[c]
                    line = {k: v for k, v in res.items() if k not in ("per_layer", "worst_real", "differing")}
                    line["real_by_layer"] = [l["real"] for l in res["per_layer"]]
                    print(json.dumps(line), flush=True)
        print(json.dumps({"scene": name, "triangles": header["triangles"], "dump_seconds": round(t1 - t0, 2),
                          "embree_seconds": round(time.perf_counter() - t1, 2)}), flush=True)
    worst = [dict(scene=r["scene"], view=r["view"], depth=r["depth"], **p) for r in all_results for p in r["worst_real"]]
    summary = {"total": total, "scenes": len(manifests), "seconds": round(time.perf_counter() - t_start, 1)}
    if worst:
        summary["worst_real"] = worst[:WORST]
    print(json.dumps(summary, indent=1))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"summary": summary, "results": all_results}, indent=1))
    if total["real"] > 0:
        print(f"embree_check: {total['real']} real pixel-layers: the tracer and Embree disagree", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
