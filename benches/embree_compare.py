#!/usr/bin/env python3
"""Core-for-core throughput of mirrorvis' tracer (obvhs BVH2) against Embree on the same rays.

Needs `pip install embreex numpy` (not a test dependency). Usage:
    python3 benches/embree_compare.py [MANIFEST VIEW WxH]
It runs `cargo run --release --example dump_rays`, which writes the view's primary rays and the
shading-mesh triangles and times obvhs on one thread; then times embreex's single-threaded
`run()` on the same rays (best of 12) and prints both and the ratio.
"""
import os, json, subprocess, sys, tempfile, time, pathlib
import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

manifest, view, size = (sys.argv[1:4] if len(sys.argv) >= 4 else ("scenes/staircase2/scene.toml", "default", "1280x720"))
with tempfile.TemporaryDirectory() as d:
    out = subprocess.run(["cargo", "run", "-q", "--release", "--example", "dump_rays", "--", manifest, view, size, d], check=True, capture_output=True, text=True).stdout
    ours = json.loads(out.strip().splitlines()[-1])
    rays = np.fromfile(pathlib.Path(d) / "rays.f32", dtype="<f4").reshape(-1, 6)
    tris = np.fromfile(pathlib.Path(d) / "tris.f32", dtype="<f4").reshape(-1, 3, 3)
scene = rtcs.EmbreeScene()
TriangleMesh(scene, tris)
origins = np.ascontiguousarray(rays[:, :3]); dirs = np.ascontiguousarray(rays[:, 3:])
best = float("inf")
for _ in range(12):
    t0 = time.perf_counter(); ids = scene.run(origins, dirs); best = min(best, time.perf_counter() - t0)
embree_mrays = len(rays) / best / 1e6
hits = int((ids >= 0).sum())
print(json.dumps({"scene": manifest, "view": view, "size": size, "rays": len(rays), "triangles": len(tris),
                  "obvhs_mrays_per_s_1_thread": round(ours["obvhs_mrays_per_s"], 3), "embree_mrays_per_s_1_thread": round(embree_mrays, 3),
                  "ratio_obvhs_over_embree": round(ours["obvhs_mrays_per_s"] / embree_mrays, 3), "hits_obvhs": ours["hits"], "hits_embree": hits}, indent=1))
