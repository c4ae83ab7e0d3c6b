#!/usr/bin/env bash
# The speed checks that need a real GPU, in one command (benches/README.md, "GPU check"):
# Table 1 of paper-hall at 1024×768 and 1920×1080, the paper-preset bake with both ID sources,
# and the frame benches; one JSON with the adapter's name and every figure.
#
#   benches/gpu-check.sh [--reduced] [--out DIR]
#
# On a real GPU the whole run (release build included) fits in 8 minutes. --reduced runs the
# same steps small (two-mirrors, fast preset, 320×240 and 640×360, one timed frame, no
# criterion bench) so
# that lavapipe can run it in the tests (tests/gpu_check.rs). MIRRORVIS=PATH uses that binary
# instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."

reduced=0
out=target/gpu-check
while [ $# -gt 0 ]; do
    case "$1" in
        --reduced) reduced=1 ;;
        --out) out="$2"; shift ;;
        *) echo "gpu-check: unknown argument '$1' (--reduced, --out DIR)" >&2; exit 2 ;;
    esac
    shift
done
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
mkdir -p "$out"
bin="${MIRRORVIS:-}"
if [ -z "$bin" ]; then
    cargo build --release --locked --bin mirrorvis
    bin=target/release/mirrorvis
fi
scene=scenes/paper-hall/scene.toml
if [ "$reduced" = 1 ]; then
    scene=scenes/two-mirrors/scene.toml; preset=fast; sizes="320x240 640x360"; repeats=1
else
    preset=paper; sizes="1024x768 1920x1080"; repeats=9
fi

start=$(date +%s)
for source in ray gpu; do
    "$bin" bake "$scene" --preset "$preset" --source "$source" --out "$out/$source.pvs"
done
for size in $sizes; do
    "$bin" table1 "$scene" --pvs "$out/gpu.pvs" --size "$size" --repeats "$repeats" --out "$out/table1-$size" >/dev/null
done
bench_json="[]"
if [ "$reduced" = 0 ]; then
    cargo bench --locked --bench walk -- --sample-size 10 --warm-up-time 1 --measurement-time 3
    # criterion's estimates, one object per benchmark id.
    bench_json="["
    sep=""
    for f in target/criterion/*/*/new/estimates.json; do
        [ -f "$f" ] || continue
        id=$(dirname "$(dirname "$f")"); id=${id#target/criterion/}
        bench_json+="$sep{\"id\": \"$id\", \"estimates\": $(cat "$f")}"
        sep=", "
    done
    bench_json+="]"
fi
seconds=$(( $(date +%s) - start ))

adapter=$(sed -n 's/^ *"adapter": "\(.*\)",$/\1/p' "$out/table1-${sizes%% *}/table1.json" | head -n 1)
{
    printf '{\n  "adapter": "%s",\n  "reduced": %s,\n  "seconds": %s,\n' "$adapter" "$([ $reduced = 1 ] && echo true || echo false)" "$seconds"
    printf '  "bake": {\n    "ray": %s,\n    "gpu": %s\n  },\n' "$(cat "$out/ray.pvs.json")" "$(cat "$out/gpu.pvs.json")"
    printf '  "table1": ['
    sep=""
    for size in $sizes; do
        printf '%s\n    %s' "$sep" "$(cat "$out/table1-$size/table1.json")"
        sep=","
    done
    printf '\n  ],\n  "walk_bench": %s\n}\n' "$bench_json"
} > "$out/gpu-check.json.tmp"
mv "$out/gpu-check.json.tmp" "$out/gpu-check.json"
echo "gpu-check: adapter '$adapter', ${seconds} s -> $out/gpu-check.json"
