#!/usr/bin/env bash
# What multisampling costs a capture, as docs/PERFORMANCE.md reports it: `marrow capture` of 24
# CesiumMan frames at 512x512 (PNGs written) with --msaa 1 and --msaa 4, whole process, wall
# time and CPU time (user + system of every thread, lavapipe's and the PNG encoders' included).
#
#   tools/bench_msaa.sh [ROUNDS]   (default 11)
#
# The two settings alternate within each round, after one warm-up run of each; the figures are
# the medians over the rounds. Needs a release build (`cargo build --release`), or the binary in
# $MARROW.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-11}
marrow=${MARROW:-target/release/marrow}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work" "$rounds" "$marrow" <<'PY'
import resource, statistics, subprocess, sys, time
work, rounds, marrow = sys.argv[1], int(sys.argv[2]), sys.argv[3]
model = "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb"

def run(msaa):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([marrow, "capture", model, "--frames", "24", "--size", "512x512",
                    "--msaa", msaa, "--out", f"{work}/msaa{msaa}"], check=True, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu

settings = ["1", "4"]
for msaa in settings:
    run(msaa)
walls = {m: [] for m in settings}
cpus = {m: [] for m in settings}
for r in range(rounds):
    for msaa in settings if r % 2 == 0 else reversed(settings):
        wall, cpu = run(msaa)
        walls[msaa].append(wall)
        cpus[msaa].append(cpu)
print(f"24 CesiumMan frames, 512x512, medians of {rounds} alternating runs")
print("| --msaa | wall | frames/s (wall) | CPU time | CPU per frame |")
print("|---:|---:|---:|---:|---:|")
for msaa in settings:
    wall, cpu = statistics.median(walls[msaa]), statistics.median(cpus[msaa])
    print(f"| {msaa} | {wall * 1e3:.0f} ms | {24 / wall:.0f} | {cpu * 1e3:.0f} ms | {cpu / 24 * 1e3:.1f} ms |")
PY
