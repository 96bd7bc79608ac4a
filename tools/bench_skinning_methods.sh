#!/usr/bin/env bash
# What dual-quaternion skinning costs over linear blending, as docs/PERFORMANCE.md reports it:
# `marrow bench` of 100 Foxes on the vertex path at 1280x720 with --skinning-method linear and
# dual-quaternion, alternating (the order reversing every round) after one warm-up run of each.
# Per run: bench's median frame time and GPU time, and the process's CPU time (user + system,
# every thread, lavapipe's included); each round also runs both methods at a fifth of the frames,
# so that the CPU time per frame is the difference over the extra frames, free of start-up. The
# figures are medians over the rounds, the ratios those of each round (median, lowest, highest).
# On a machine shared with other work, CPU time per frame is the steadier measure: wall time
# counts the other work's time slices too.
#
#   tools/bench_skinning_methods.sh [ROUNDS] [INSTANCES] [FRAMES]   (defaults 7, 100 and 300)
#
# Needs a release build (`cargo build --release`), or the binary in $MARROW. With $BASELINE set
# to another build's binary, its default (linear blending) runs in every round as well, to check
# that a change leaves linear blending as fast as it was.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-7}
instances=${2:-100}
frames=${3:-300}
marrow=${MARROW:-target/release/marrow}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work" "$rounds" "$instances" "$frames" "$marrow" "${BASELINE:-}" <<'PY'
import json, resource, statistics, subprocess, sys
work, rounds, instances, frames, marrow, baseline = sys.argv[1:7]
rounds, frames = int(rounds), int(frames)
short = frames // 5
configs = [("linear", marrow, ["--skinning-method", "linear"]),
           ("dual-quaternion", marrow, ["--skinning-method", "dual-quaternion"])]
if baseline:
    # A build from before --skinning-method may lack the flag: its default is linear blending.
    configs.append(("linear, baseline build", baseline, []))

def run(i, n):
    label, binary, method = configs[i]
    out = f"{work}/{i}.json"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([binary, "bench", "--instances", instances, "--skinning", "vertex",
                    "--size", "1280x720", "--frames", str(n), *method, "--json", out],
                   check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    c = json.load(open(out))["configs"][0]
    return c["frame_ms"]["median"], c["gpu_total_ms"]["median"], cpu

for i in range(len(configs)):
    run(i, short)
wall = [[] for _ in configs]
gpu = [[] for _ in configs]
cpu = [[] for _ in configs]
for r in range(rounds):
    order = list(range(len(configs)))
    if r % 2 == 1:
        order.reverse()
    for i in order:
        f, g, long_cpu = run(i, frames)
        _, _, short_cpu = run(i, short)
        wall[i].append(f)
        gpu[i].append(g)
        cpu[i].append((long_cpu - short_cpu) / (frames - short) * 1e3)
med = statistics.median
print(f"{instances} Foxes, vertex path, 1280x720, {rounds} alternating rounds of {frames} + "
      f"{short} frames a method")
print("| method | frame (wall) | GPU (wall) | CPU time a frame | CPU / linear's (lowest, highest) | wall / linear's (lowest, highest) |")
print("|---|---:|---:|---:|---:|---:|")
for i, (label, _, _) in enumerate(configs):
    c = [a / b for a, b in zip(cpu[i], cpu[0])]
    w = [a / b for a, b in zip(wall[i], wall[0])]
    print(f"| {label} | {med(wall[i]):.2f} ms | {med(gpu[i]):.2f} ms | {med(cpu[i]):.2f} ms "
          f"| {med(c):.3f} ({min(c):.3f}, {max(c):.3f}) | {med(w):.3f} ({min(w):.3f}, {max(w):.3f}) |")
PY
