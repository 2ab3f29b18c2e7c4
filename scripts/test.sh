#!/usr/bin/env bash
# The project's test command: installs what the tests need (Mesa's lavapipe
# Vulkan driver, so the GPU tests have an adapter on a machine without a
# GPU), then runs every test in release mode (the GPU tests sample over 2^24
# points, and release shares its build with the benches and the binary).
set -euo pipefail
cd "$(dirname "$0")/.."

have_lavapipe() {
    ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 && ldconfig -p | grep -q libvulkan.so.1
}

if ! have_lavapipe; then
    echo "test.sh: installing Mesa's lavapipe (mesa-vulkan-drivers)" >&2
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi

# lavapipe is installed now: a GPU test that finds no adapter must fail.
export SPLAJN_REQUIRE_GPU="${SPLAJN_REQUIRE_GPU:-1}"
# Harmless noise from the Vulkan loader otherwise.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

cargo test --release --all-targets "$@"
cargo test --release --doc
TARGET="${CARGO_TARGET_DIR:-$PWD/target}"

# A renderer's use of the library: the example tessellates the groom into
# its own vertex buffers, draws it, and fails unless the picture shows hair
# across the frame.
cargo run --release -q --example render_groom -- "$TARGET/groom.png"
# The same strands as tube meshes (frames and splajn::mesh), lit by their normals.
cargo run --release -q --example render_groom -- --tubes "$TARGET/groom-tubes.png"

# The lean feature sets build, without the command's crates, and the
# library's docs build without a warning (every public item documented).
./scripts/features.sh
RUSTDOCFLAGS="-D warnings" cargo doc --quiet --no-deps --lib
# No clippy warning in any target (where the toolchain has clippy).
if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --quiet --release --all-targets -- -D warnings
fi

# The Python package (python/): a virtualenv in target/pyenv, the package
# built into it against this checkout (sharing the build above), then its
# tests, which compare with the command built above, read its USD output
# with the real USD library (usd-core), and run
# examples/dask_groom.py on a 2-worker LocalCluster.
VENV="$TARGET/pyenv"
[ -x "$VENV/bin/python" ] || "${PYTHON:-python3}" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check maturin numpy pytest scipy "dask[distributed]" usd-core
(cd python && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" CARGO_TARGET_DIR="$TARGET" maturin develop --release -q)
cargo run --release -q --example make_groom -- 20000 16 "$TARGET/py-groom.hair" >/dev/null
SPLAJN_BIN="$TARGET/release/splajn" SPLAJN_TEST_GROOM="$TARGET/py-groom.hair" "$VENV/bin/python" -m pytest -q -p no:cacheprovider python/tests

# Fuzz each target briefly (scripts/fuzz.sh; longer runs: scripts/fuzz.sh 600).
./scripts/fuzz.sh "${SPLAJN_FUZZ_SECONDS:-20}"
