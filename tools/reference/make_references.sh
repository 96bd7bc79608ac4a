#!/usr/bin/env bash
# Regenerates tests/reference/*.json with three.js (see three_pose.mjs). Needs Node.js and npm.
set -euo pipefail
cd "$(dirname "$0")"
npm install --no-audit --no-fund --silent
out=../../tests/reference
mkdir -p "$out"
for model in ../../assets/Fox.glb ../../tests/assets/*/glTF*/*.gl* ../../tests/assets/Tentacle.gltf ../../tests/assets/Morph*.gltf ../../tests/assets/CandyWrapper.gltf ../../tests/assets/millipede_64.glb; do
    name=$(basename "$model")
    vertices=48
    [ "$name" = InterpolationTest.glb ] && vertices=8
    node three_pose.mjs "$model" "$out/${name%.*}.json" "$vertices"
done
