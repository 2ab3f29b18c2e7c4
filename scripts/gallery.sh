#!/usr/bin/env bash
# Renders every input of examples/gallery/ to SVG and PNG with `splajn plot`,
# plus the blending functions of each basis, and refreshes the committed
# sample data (tests/gallery.rs compares it with a fresh evaluation).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/splajn
for f in examples/gallery/*.json; do
    case "$f" in *.samples.json) continue ;; esac
    name=$(basename "$f" .json)
    "$bin" plot "$f" -o "examples/gallery/$name.svg" --title "$name"
    "$bin" plot "$f" -o "examples/gallery/$name.png" --title "$name"
done
"$bin" plot --basis hermite -o examples/gallery/basis-hermite.png
"$bin" plot --basis cardinal --tension 0 -o examples/gallery/basis-cardinal-s0.5.png
"$bin" plot --basis kochanek-bartels --tension 0.3 --bias 0.5 --continuity -0.5 -o examples/gallery/basis-kochanek-bartels.png
SPLAJN_UPDATE_GALLERY=1 cargo test --release --quiet --test gallery
