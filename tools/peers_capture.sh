#!/usr/bin/env bash
# Headless capture side by side with its peers (F3D 4.0 and Blender 5.2 as the `bpy` module,
# installed outside the repository by the peers' setup_capture.sh under $PEERS/capture), in one
# run, alternating: CesiumMan, 24 frames at t = i/30 s, 512x512 PNGs, no anti-aliasing in any
# of the three (the peers' scripts turn theirs off). Prints each round, then the medians and
# marrow's speed-up over Blender's render loop and over F3D's whole process.
# Usage: tools/peers_capture.sh PEER_TOOLS_DIR [ROUNDS=3] [MARROW_FLAGS...]
#   PEER_TOOLS_DIR holds run_capture.sh; PEERS (default /tmp/peers) where it installed them.
set -euo pipefail
tools=$1; rounds=${2:-3}; shift $(( $# < 2 ? $# : 2 ))
model=tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb
marrow=${MARROW:-target/release/marrow}
[ -x "$marrow" ] || { echo "peers_capture: build marrow first (cargo build --release)" >&2; exit 1; }
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
now() { date +%s.%N; }
# One untimed run of each first: the peers' first run fills Mesa's shader cache.
"$tools/run_capture.sh" f3d "$model" "$out/f3d" 24 512 >/dev/null
"$tools/run_capture.sh" bpy "$model" "$out/bpy" 24 512 >/dev/null
"$marrow" capture "$model" --frames 24 --fps 30 --size 512x512 --out "$out/marrow" "$@" >/dev/null
m=() b=() f=()
for r in $(seq "$rounds"); do
    t0=$(now)
    "$marrow" capture "$model" --frames 24 --fps 30 --size 512x512 --out "$out/marrow" "$@" >/dev/null
    m+=("$(awk -v a="$(now)" -v b="$t0" 'BEGIN {print a - b}')")
    b+=("$("$tools/run_capture.sh" bpy "$model" "$out/bpy" 24 512 | sed -n 's/^BPY_RENDER_S=//p')")
    t0=$(now)
    "$marrow" capture "$model" --frames 24 --fps 30 --size 512x512 --out "$out/marrow" "$@" >/dev/null
    m+=("$(awk -v a="$(now)" -v b="$t0" 'BEGIN {print a - b}')")
    f+=("$("$tools/run_capture.sh" f3d "$model" "$out/f3d" 24 512 | sed -n 's/^F3D_TOTAL_S=//p')")
    printf 'round %d: marrow %.3f %.3f s, bpy render loop %s s, f3d whole process %s s\n' \
        "$r" "${m[-2]}" "${m[-1]}" "${b[-1]}" "${f[-1]}"
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }
mm=$(median "${m[@]}"); bm=$(median "${b[@]}"); fm=$(median "${f[@]}")
printf 'medians: marrow whole process %.3f s, bpy render loop %.3f s, f3d whole process %.3f s\n' "$mm" "$bm" "$fm"
printf 'marrow faster than bpy render loop: %.1fx, than f3d whole process: %.1fx\n' \
    "$(awk -v a="$bm" -v b="$mm" 'BEGIN {print a / b}')" "$(awk -v a="$fm" -v b="$mm" 'BEGIN {print a / b}')"
