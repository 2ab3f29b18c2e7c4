#!/usr/bin/env bash
# Builds the fuzz targets of fuzz/ and runs each for SECONDS (default 60),
# one after the other: the JSON contract, the .hair reader, the whole
# eval pipeline and the command's streaming path. Stable Rust is enough: the sanitizer-coverage
# instrumentation libFuzzer needs comes from stable codegen flags (cargo
# fuzz, on nightly, adds AddressSanitizer; `cargo fuzz run TARGET` works
# there too). libfuzzer-sys compiles libFuzzer with the system's C++
# compiler.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#
# Seeds are fuzz/seeds/TARGET/ (committed: examples/ and past findings); what the
# fuzzer finds interesting goes to fuzz/corpus/TARGET/ and a crash, abort,
# leak-free OOM or hang to fuzz/artifacts/TARGET/ (both ignored by git).
# Exits non-zero if any target finds one. Reproduce a finding with
#   fuzz/target/<host>/release/TARGET fuzz/artifacts/TARGET/crash-…
set -euo pipefail
cd "$(dirname "$0")/.."

secs="${1:-60}"
[[ $secs =~ ^[1-9][0-9]*$ ]] || { echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...] (SECONDS a positive integer, not '$secs')" >&2; exit 2; }
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(json_contract hair_reader eval_pipeline command_stream)

host=$(rustc -vV | sed -n 's/^host: //p')
# Only the target crates get the flags (--target keeps them off build
# scripts and proc macros), as with cargo fuzz.
export RUSTFLAGS="--cfg fuzzing -Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares -Cdebug-assertions -Coverflow-checks"
# Its own target directory whatever CARGO_TARGET_DIR says: the binaries are run from there.
export CARGO_TARGET_DIR="$PWD/fuzz/target"
(cd fuzz && cargo build --locked --release --target "$host" --bins)

status=0
for t in "${targets[@]}"; do
    mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
    echo "fuzz.sh: $t for ${secs}s" >&2
    # 2 GiB RSS and 10 s per input: beyond either is a finding. (libFuzzer
    # enforces -malloc_limit_mb, one allocation of 256 MiB, only through a
    # sanitizer runtime's malloc hooks: under `cargo fuzz` with
    # AddressSanitizer, not in this stable build.)
    [ -x "fuzz/target/$host/release/$t" ] || { echo "fuzz.sh: no target $t" >&2; exit 2; }
    if ! "fuzz/target/$host/release/$t" "fuzz/corpus/$t" "fuzz/seeds/$t" \
        -max_total_time="$secs" -rss_limit_mb=2048 -malloc_limit_mb=256 -timeout=10 -max_len=65536 \
        -artifact_prefix="fuzz/artifacts/$t/" -print_final_stats=1; then
        echo "fuzz.sh: $t found a problem; see fuzz/artifacts/$t/" >&2
        status=1
    fi
done
exit $status
