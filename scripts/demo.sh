#!/usr/bin/env bash
# The main job: install what is missing, build, then make the built-in example (procedural
# smoke, a ground, a ball and, with embree-tools, the furball hair), bake its deep shadow map
# and render it with map shadows, comparing against traced shadows.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
out=out/example
build/apps/dsm example -o "$out"
build/apps/dsm bake "$out/scene.json" -o "$out/smoke.dtex"
build/apps/dsm info "$out/smoke.dtex"
build/apps/dsm render "$out/scene.json" --map "$out/smoke.dtex" -o "$out/render.png" --compare
echo "The picture is $out/render.png"
