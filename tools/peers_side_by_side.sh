#!/usr/bin/env bash
# The animation step of marrow and of ozz-animation 0.16, side by side on this machine, as
# docs/PERFORMANCE.md reports it: Fox (clip 0, Survey) and CesiumMan (clip 0), 1 and 1000
# characters, one thread, both pinned to the same CPU, the two programs alternating, ROUNDS
# rounds; the figure is the median over the rounds of each run's median nanoseconds per
# character (and per skin joint), with marrow / ozz, and the same for the fastest round of each
# (on a shared machine, the round least disturbed by other work).
#
#   tools/peers_side_by_side.sh [ROUNDS] [CPU]   (default 5 rounds on CPU 1)
#
# Both do the same per frame: every character advances its own looping clock by 1/60 s
# (character i starting at the fraction frac(i × 0.618…) of the clip), samples the clip, turns
# local transforms into model-space matrices and multiplies them by the skin's inverse bind
# matrices; every frame is timed, warm-up frames first (100,000 frames for one character,
# max(2000, 2,000,000 / N) for N, a tenth more warm-up). ozz plays the clip as its gltf2ozz
# importer left it (keys reduced within its default tolerance), marrow exactly as stored.
#
# What each counts as a joint: ozz's skeleton holds the skin's joints only (Fox 24,
# CesiumMan 19: the 'joints' it prints equals its 'skin_joints'); marrow poses every node (Fox
# 26, CesiumMan 22: the root and mesh nodes above the skeleton too) and divides by the skin's
# joints. Per-joint figures below are per skin joint for both.
#
# The peer is not part of this repository: build it once with the peers' setup (ozz_bench and
# its .ozz files from gltf2ozz under $PEERS, default /tmp/peers: $PEERS/ozz_bench and
# $PEERS/ozz_data/{Fox_skeleton,Fox_Survey,CesiumMan_skeleton,CesiumMan_animation_0}.ozz beside
# Fox.glb and CesiumMan.glb). marrow is the release build ($MARROW, default
# ${CARGO_TARGET_DIR:-target}/release/marrow). FRAMES overrides the frame count of both.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
cpu=${2:-1}
peers=${PEERS:-/tmp/peers}
marrow=${MARROW:-${CARGO_TARGET_DIR:-target}/release/marrow}
data=$peers/ozz_data
for f in "$peers/ozz_bench" "$data/Fox_Survey.ozz" "$data/CesiumMan_animation_0.ozz" "$marrow"; do
    [[ -e $f ]] || { echo "peers_side_by_side.sh: $f is missing" >&2; exit 1; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# case: name, marrow's model file, ozz skeleton, ozz animation, the glTF ozz reads its skin from
cases=(
    "Fox assets/Fox.glb Fox_skeleton.ozz Fox_Survey.ozz Fox.glb"
    "CesiumMan tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb CesiumMan_skeleton.ozz CesiumMan_animation_0.ozz CesiumMan.glb"
)
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg); CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-)"
for round in $(seq "$rounds"); do
    for n in 1 1000; do
        for c in "${cases[@]}"; do
            read -r name model skeleton animation gltf <<<"$c"
            # ozz first in odd rounds, marrow first in even ones.
            for who in $( ((round % 2)) && echo "ozz marrow" || echo "marrow ozz"); do
                if [[ $who == ozz ]]; then
                    line=$(taskset -c "$cpu" "$peers/ozz_bench" "$data/$skeleton" "$data/$animation" \
                        "$data/$gltf" "$name" "$n" ${FRAMES:-})
                    char=$(sed -E 's/.* ns_per_char=([0-9.]+).*/\1/' <<<"$line")
                    joints=$(sed -E 's/.* skin_joints=([0-9]+).*/\1/' <<<"$line")
                else
                    taskset -c "$cpu" "$marrow" bench "$model" --animation-only --clip 0 \
                        --instances "$n" --threads 1 ${FRAMES:+--frames $FRAMES} \
                        --json "$work/m.json" >/dev/null
                    char=$(jq '.animation_only.ns_per_character.median' "$work/m.json")
                    joints=$(jq '.animation_only.joints' "$work/m.json")
                fi
                echo "$name $n $who $round $char $joints" >>"$work/runs"
                echo "round $round: $who $name ×$n: $char ns per character" >&2
            done
        done
    done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$work/runs" <<'EOF'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    name, n, who, _, char, joints = line.split()
    runs.setdefault((name, int(n)), {}).setdefault(who, []).append((float(char), int(joints)))
print(f"{'model':<10} {'chars':>5} {'ozz ns/char':>12} {'marrow ns/char':>15} {'ozz ns/joint':>13} "
      f"{'marrow ns/joint':>16} {'marrow/ozz':>11} {'fastest: ozz':>13} {'marrow':>7} {'ratio':>6}"
      "   rounds (ozz | marrow)")
for (name, n), who in runs.items():
    o = statistics.median(c for c, _ in who["ozz"])
    m = statistics.median(c for c, _ in who["marrow"])
    fo = min(c for c, _ in who["ozz"])
    fm = min(c for c, _ in who["marrow"])
    oj, mj = who["ozz"][0][1], who["marrow"][0][1]
    each = lambda w: " ".join(f"{c:.0f}" for c, _ in who[w])
    print(f"{name:<10} {n:>5} {o:>12.1f} {m:>15.1f} {o / oj:>13.2f} {m / mj:>16.2f} {m / o:>11.2f}"
          f" {fo:>13.1f} {fm:>7.1f} {fm / fo:>6.2f}   {each('ozz')} | {each('marrow')}")
EOF
