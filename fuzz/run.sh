#!/usr/bin/env bash
# Fuzzes import + sampling + CPU skinning, seeded from ../shared/assets and tests/models.
#   fuzz/run.sh [SECONDS]   (default 3600; needs the nightly toolchain and cargo-fuzz)
set -euo pipefail
cd "$(dirname "$0")/.."
corpus=fuzz/corpus/import_pose
mkdir -p "$corpus" fuzz/artifacts/import_pose
cp -n ../shared/assets/*/glTF*/*.gl* ../shared/assets/*/COLLADA/*.dae tests/models/*.gl* "$corpus"/ 2>/dev/null || true
cargo +nightly fuzz run import_pose "$corpus" -- \
    -max_total_time="${1:-3600}" -rss_limit_mb=2048 -timeout=5 -max_len=1048576 -print_final_stats=1
