#!/usr/bin/env bash
# Raster against tracer on any scene, with the command line a user has: for every named view of
# each MANIFEST, depths 1 and 3 (DEPTHS), every adapter backend (BACKENDS), `mirrorvis trace`,
# `mirrorvis render` (brute force) and `mirrorvis compare --scene`, which classifies every
# mismatched pixel (tie / edge / real; the tolerances.toml beside the scene, else the defaults).
# One line per frame pair with tie/edge/real per ID layer; exits 1 if any pixel is real.
#
#   benches/raster_check.sh [MANIFEST ...]      (SIZE=320x240 DEPTHS="1 3" BACKENDS="vulkan gl")
set -euo pipefail
if [ $# -eq 0 ]; then
    echo "usage: benches/raster_check.sh MANIFEST ..." >&2
    exit 2
fi
root="$(cd "$(dirname "$0")/.." && pwd)"
(cd "$root" && cargo build --release --locked --quiet)
bin=$root/target/release/mirrorvis
size=${SIZE:-320x240}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
real_total=0
# Runs a command, showing its output only when it fails.
quiet() {
    "$@" >"$tmp/log" 2>&1 || { cat "$tmp/log" >&2; exit 1; }
}
for manifest in "$@"; do
    views=$(sed -n 's/^\[views\.\([A-Za-z0-9_-]*\)\]$/\1/p' "$manifest")
    if [ -z "$views" ]; then
        echo "$manifest: no [views.NAME] to check" >&2
        exit 2
    fi
    for view in $views; do
        for depth in ${DEPTHS:-1 3}; do
            quiet "$bin" trace "$manifest" --view "$view" --size "$size" --depth "$depth" --out "$tmp/trace"
            for backend in ${BACKENDS:-vulkan gl}; do
                WGPU_BACKEND=$backend quiet "$bin" render "$manifest" --view "$view" --size "$size" --depth "$depth" \
                    --out "$tmp/render"
                quiet "$bin" compare "$tmp/trace" "$tmp/render" --scene "$manifest" --json "$tmp/c.json"
                line=$(python3 - "$tmp/c.json" <<'PY'
import json, sys
layers = json.load(open(sys.argv[1]))["classes"]["layers"]
print(sum(l["real"] for l in layers), " ".join(f"{l['tie']}/{l['edge']}/{l['real']}" for l in layers))
PY
)
                real=${line%% *}
                real_total=$((real_total + real))
                echo "$manifest $view d$depth $backend tie/edge/real per layer ${line#* }"
            done
        done
    done
done
echo "real pixel-layers: $real_total"
[ "$real_total" -eq 0 ]
