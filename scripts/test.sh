#!/usr/bin/env bash
# The project's test command: installs what the tests need (Mesa's lavapipe
# Vulkan driver, so the GPU tests have an adapter on a machine without a
# GPU), then runs every test in release mode (the GPU tests sample over 2^24
# points, and release shares its build with the benches and the binary).
set -euo pipefail
cd "$(dirname "$0")/.."

# (grep -q on a here-string: `ldconfig -p | grep -q` under pipefail fails
# whenever grep exits before ldconfig has written everything: SIGPIPE, 141.)
have_lavapipe() {
    # (ldconfig is in /usr/sbin, not on a Debian user's PATH.)
    compgen -G '/usr/share/vulkan/icd.d/lvp_icd*.json' >/dev/null && grep -q 'libvulkan\.so\.1 ' <<<"$(PATH="$PATH:/sbin:/usr/sbin" ldconfig -p)"
}
have_venv() { "${PYTHON:-python3}" -c 'import ensurepip, venv' 2>/dev/null; }

pkgs=()
have_lavapipe || pkgs+=(mesa-vulkan-drivers libvulkan1)
command -v c++ >/dev/null || pkgs+=(g++)                # libfuzzer-sys (scripts/fuzz.sh)
have_venv || pkgs+=(python3 python3-venv)               # target/pyenv
if [ ${#pkgs[@]} -gt 0 ]; then
    echo "test.sh: installing ${pkgs[*]}" >&2
    SUDO=()
    if [ "$(id -u)" != 0 ]; then
        command -v sudo >/dev/null || { echo "test.sh: need root or sudo to apt-get install ${pkgs[*]}" >&2; exit 1; }
        SUDO=(sudo -n)
    fi
    apt=("${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600)
    "${apt[@]}" update -qq
    "${apt[@]}" install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null
    have_lavapipe || { echo "test.sh: lavapipe still missing after apt-get install" >&2; exit 1; }
fi

# lavapipe is installed now: a GPU test that finds no adapter must fail.
export SPLAJN_REQUIRE_GPU="${SPLAJN_REQUIRE_GPU:-1}"
# Harmless noise from the Vulkan loader otherwise.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

cargo test --locked --release --all-targets "$@"
cargo test --release --doc
TARGET=$(realpath -m "${CARGO_TARGET_DIR:-target}")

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
elif [ -n "${CI:-}" ] && [ "${SPLAJN_REQUIRE_CLIPPY:-1}" = 1 ]; then
    echo "test.sh: no clippy (rustup component add clippy)" >&2; exit 1
fi

# The Python package (python/): a virtualenv in target/pyenv, the package
# built into it against this checkout (sharing the build above), then its
# tests, which compare with the command built above, read its USD output
# with the real USD library (usd-core), and run
# examples/dask_groom.py on a 2-worker LocalCluster.
VENV="$TARGET/pyenv"
[ -x "$VENV/bin/python" ] || "${PYTHON:-python3}" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check -c python/constraints.txt "maturin>=1.5,<2" numpy pytest scipy "dask[distributed]" usd-core
(cd python && VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" CARGO_TARGET_DIR="$TARGET" maturin develop --release -q)
cargo run --release -q --example make_groom -- 20000 16 "$TARGET/py-groom.hair" >/dev/null
SPLAJN_BIN="$TARGET/release/splajn" SPLAJN_TEST_GROOM="$TARGET/py-groom.hair" "$VENV/bin/python" -m pytest -q -p no:cacheprovider python/tests

# Fuzz each target briefly (scripts/fuzz.sh; longer runs: scripts/fuzz.sh 600).
./scripts/fuzz.sh "${SPLAJN_FUZZ_SECONDS:-20}"
