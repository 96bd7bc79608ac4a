#!/usr/bin/env bash
# Regenerates tests/reference/*.json with three.js (see three_pose.mjs). Needs Node.js and npm.
set -euo pipefail
cd "$(dirname "$0")"
npm install --no-audit --no-fund --silent
shared=../../../shared/assets
out=../../tests/reference
mkdir -p "$out"
for model in "$shared"/*/glTF*/*.gl* ../../tests/models/Tentacle.gltf ../../tests/models/millipede_64.glb; do
    name=$(basename "$model")
    vertices=48
    [ "$name" = InterpolationTest.glb ] && vertices=8
    node three_pose.mjs "$model" "$out/${name%.*}.json" "$vertices"
done
