#!/usr/bin/env bash
# Installs what is missing, builds (release) and runs the main job: the paper's case studies
# (Tables 3-4, Figures 3-4) into out/paper/. Extra arguments go to `r2r paper`.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target r2r
./build/release/r2r paper --out out/paper "$@"
