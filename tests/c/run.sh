#!/usr/bin/env bash
# C test of the C ABI: emit the wrappers and headers with `cargo xtask gen --c-header`, build
# libquadcable.a from them (firmware/staticlib, host target), compile tests/c/test_capi.c with gcc
# (and the headers as C++ with g++, when present), write the reference vectors with
# `cargo xtask firmware --c-vectors`, run the test (under valgrind when present), run it again
# and compare the digests (bit-identical outputs across runs).
#
#   tests/c/run.sh            the test (what CI runs)
#   tests/c/run.sh --native   also build the library with -C target-cpu=native and compare its
#                             outputs bit for bit with the default build's
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
native=0
for arg in "$@"; do
    case "$arg" in
        --native) native=1 ;;
        *) echo "usage: tests/c/run.sh [--native]" >&2; exit 2 ;;
    esac
done

work=$root/target/c-test
gen=$work/gen
rm -rf "$gen"
mkdir -p "$gen"
CC=${CC:-gcc}
host=$(rustc -vV | sed -n 's/^host: //p')

echo "== cargo xtask gen --c-header (links3, links5 f32, links2 with bake2.json's parameters)"
cargo xtask gen --links 3 --c-header --out "$gen" >/dev/null
cargo xtask gen --links 5 --scalar f32 --c-header --out "$gen" >/dev/null
cargo xtask gen --links 2 --bake tests/c/bake2.json --c-header --out "$gen" >/dev/null
ls "$gen"

build_lib() { # $1: target folder, then extra RUSTFLAGS
    local dir=$1
    shift
    QUADCABLE_CAPI_DIR=$gen RUSTFLAGS="$*" cargo build --release -q \
        --manifest-path firmware/Cargo.toml --target-dir "$dir" --target "$host" \
        -p quadcable-staticlib
    echo "$dir/$host/release/libquadcable.a"
}

echo "== libquadcable.a (firmware/staticlib, $host)"
lib=$(build_lib "$root/target/firmware")

echo "== $CC test_capi.c"
# --gc-sections, as firmware links do: only what is called is kept (docs/firmware.md).
$CC -std=c99 -O2 -Wall -Wextra -Werror -pedantic -I "$gen" tests/c/test_capi.c "$lib" -lm \
    -Wl,--gc-sections -o "$work/test_capi"
if command -v g++ >/dev/null; then
    echo "== g++: the headers compile as C++"
    printf '#include "quadcable_links3.h"\n#include "quadcable_links2.h"\n#include "quadcable_links5_f32.h"\nint main() { return QUADCABLE_OK; }\n' \
        > "$work/headers.cpp"
    g++ -std=c++11 -Wall -Wextra -Werror -pedantic -I "$gen" "$work/headers.cpp" "$lib" \
        -Wl,--gc-sections -o "$work/headers_cpp"
    "$work/headers_cpp"
fi

echo "== cargo xtask firmware --c-vectors"
cargo xtask firmware --c-vectors "$work/vectors.txt" \
    --cases tests/c/cases.json tests/c/bake2.json

echo "== test_capi"
if command -v valgrind >/dev/null; then
    valgrind -q --error-exitcode=3 --leak-check=full "$work/test_capi" "$work/vectors.txt" \
        | tee "$work/run1.txt"
else
    "$work/test_capi" "$work/vectors.txt" | tee "$work/run1.txt"
fi
"$work/test_capi" "$work/vectors.txt" > "$work/run2.txt"
d1=$(grep '^digest' "$work/run1.txt")
d2=$(grep '^digest' "$work/run2.txt")
if [ "$d1" != "$d2" ]; then
    echo "FAIL: two runs differ: $d1 / $d2" >&2
    exit 1
fi
echo "two runs: identical outputs ($d1)"

if [ "$native" = 1 ]; then
    echo "== -C target-cpu=native"
    nlib=$(build_lib "$root/target/firmware/native" -C target-cpu=native)
    $CC -std=c99 -O2 -I "$gen" tests/c/test_capi.c "$nlib" -lm -Wl,--gc-sections \
        -o "$work/test_capi_native"
    "$work/test_capi_native" "$work/vectors.txt" > "$work/run_native.txt" || true
    dn=$(grep '^digest' "$work/run_native.txt")
    grep -E '^(FAIL|C ABI test)' "$work/run_native.txt" || true
    if [ "$dn" = "$d1" ]; then
        echo "target-cpu=native: bit-identical outputs ($dn)"
    else
        echo "target-cpu=native: outputs DIFFER ($dn vs $d1)"
        exit 1
    fi
fi
