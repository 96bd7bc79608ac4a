#!/usr/bin/env bash
# Fuzzes import + sampling + CPU skinning, seeded from every model in the repository.
#   fuzz/run.sh [SECONDS]   (default 3600; needs the nightly toolchain and cargo-fuzz)
set -euo pipefail
cd "$(dirname "$0")/.."
corpus=fuzz/corpus/import_pose
mkdir -p "$corpus" fuzz/artifacts/import_pose
find assets tests/assets -type f \( -name "*.gl[tb]*" -o -name "*.dae" -o -name "*.fbx" \) -exec cp -n {} "$corpus"/ \;
cargo +nightly fuzz run import_pose "$corpus" -- \
    -max_total_time="${1:-3600}" -rss_limit_mb=2048 -timeout=5 -max_len=1048576 -print_final_stats=1
