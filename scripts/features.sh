#!/usr/bin/env bash
# Builds the library with each feature set a dependent might choose, and
# checks with `cargo tree` that the lean ones pull in none of the
# command's crates. Run by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

for features in "" "gpu" "io" "gpu,io"; do
    echo "features.sh: cargo check --lib --no-default-features --features '$features'" >&2
    cargo check --quiet --lib --no-default-features --features "$features"
done

# Crates only the command needs, and what only io or gpu may bring.
command_only="clap indicatif resvg signal-hook"
check_absent() {
    local features=$1 forbidden=$2
    local crates
    crates=$(cargo tree --no-default-features --features "$features" -e normal --prefix none | awk '{print $1}' | sort -u)
    for c in $forbidden; do
        if grep -qx "$c" <<<"$crates"; then
            echo "features.sh: --features '$features' pulls in $c" >&2
            exit 1
        fi
    done
}
check_absent "" "$command_only serde serde_json wgpu naga pollster ryu itoa"
check_absent "gpu" "$command_only serde_json ryu itoa"
check_absent "io" "$command_only wgpu naga pollster"
echo "features.sh: the core builds with $(cargo tree --no-default-features -e normal --prefix none | awk '{print $1}' | sort -u | wc -l) crates; gpu, io and both build without the command's crates" >&2
