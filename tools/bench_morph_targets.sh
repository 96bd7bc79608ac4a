#!/usr/bin/env bash
# What morph targets and influence sets cost on the GPU paths, as docs/PERFORMANCE.md reports
# it: `marrow bench` on generated 10,000-vertex meshes, in CPU time per frame (every thread of
# the process, lavapipe's included), so that other work on a shared machine does not count.
#
#   tools/bench_morph_targets.sh [ROUNDS] [INSTANCES]   (default 3 rounds, 10 instances)
#
# Each (mesh, path) runs twice, with 10 and with 60 measured frames after the same warm-up; the
# difference in the process's user + system time over 50 frames is one frame's CPU cost, free
# of loading, pipeline creation and shader compilation. Every configuration runs once per round,
# rounds alternate, and the figure is the median over the rounds.
#
# Meshes (made in a scratch folder by tools/make_morph_grid.py and make_many_influences.py): a
# grid with no targets, the same grid with 64 targets of which 0, 8 or 64 are animated (the rest
# weigh 0), and a skinned ribbon with 4 and with 8 influences per vertex. Needs a release build
# (`cargo build --release`), or the binary in $MARROW.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
instances=${2:-10}
marrow=${MARROW:-target/release/marrow}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 tools/make_morph_grid.py --vertices 10000 --targets 0 -o "$work/grid_0_targets.glb" >/dev/null
for active in 0 8 64; do
    python3 tools/make_morph_grid.py --vertices 10000 --targets 64 --active "$active" \
        -o "$work/grid_64_targets_${active}_active.glb" >/dev/null
done
for sets in 1 2; do
    python3 tools/make_many_influences.py --columns 625 --sets "$sets" \
        -o "$work/ribbon_$((4 * sets))_influences.gltf" >/dev/null
done
python3 - "$work" "$rounds" "$instances" "$marrow" <<'PY'
import resource, statistics, subprocess, sys
work, rounds, instances, marrow = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
models = ["grid_0_targets.glb", "grid_64_targets_0_active.glb", "grid_64_targets_8_active.glb",
          "grid_64_targets_64_active.glb", "ribbon_4_influences.gltf", "ribbon_8_influences.gltf"]
paths = ["vertex", "compute", "none"]

def cpu_seconds(model, path, frames):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([marrow, "bench", f"{work}/{model}", "--instances", instances,
                    "--skinning", path, "--frames", str(frames), "--warmup", "5",
                    "--size", "256x256"], check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)

per_frame = {}
for _ in range(rounds):
    for model in models:
        for path in paths:
            cost = (cpu_seconds(model, path, 60) - cpu_seconds(model, path, 10)) / 50
            per_frame.setdefault((model, path), []).append(cost * 1000)
print(f"CPU ms per frame, {instances} instances of 10,000 vertices at 256x256, "
      f"median of {rounds} alternating rounds")
print(f"{'mesh':30} " + " ".join(f"{p:>8}" for p in paths))
for model in models:
    row = " ".join(f"{statistics.median(per_frame[(model, p)]):8.1f}" for p in paths)
    print(f"{model.rsplit('.', 1)[0]:30} {row}")
PY
