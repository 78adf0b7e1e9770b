#!/usr/bin/env bash
# Validates `lbssd geodesics` on a real SCAPE pose against the exact MMP algorithm (pygeodesic)
# and potpourri3d's heat method, from a Python venv this script creates.
# Usage: scripts/validate_geodesics.sh [MESH] ; env LBSSD_DATA, GEO_VENV (default target/geo-venv).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
data="${LBSSD_DATA:-$root/../shared/data}"
mesh="${1:-$data/scape/Meshes/mesh000.off}"
venv="${GEO_VENV:-$root/target/geo-venv}"
[ -f "$mesh" ] || { echo "validate_geodesics: mesh not found: $mesh (set LBSSD_DATA)" >&2; exit 1; }
cargo build --release -q -p lbssd-trainer --bin lbssd
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -c "import numpy, potpourri3d, pygeodesic" 2>/dev/null \
  || "$venv/bin/pip" install -q numpy potpourri3d pygeodesic
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sources=(0 4321 9000)
args=()
for s in "${sources[@]}"; do args+=(-s "$s"); done
"$root/target/release/lbssd" geodesics "$mesh" "${args[@]}" -o "$tmp/ours.npy"
"$venv/bin/python" "$root/scripts/validate_geodesics.py" "$mesh" "$tmp/ours.npy" "${sources[@]}"
