#!/usr/bin/env bash
# Size of the C example (examples/c/servo_loop.c, under the OpenHaptics shim
# examples/c/hd_shim.h) linked against the C ABI's static library built for a
# servo loop (--profile servo), stripped and not:
#     scripts/c_example_size.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/c-example-size}"
mkdir -p "$out"
native=$(cargo rustc --profile servo -p intent-capi --lib --crate-type staticlib \
    -- --print native-static-libs 2>&1 | sed -n 's/.*native-static-libs: //p' | tail -1)
target_dir=$(cargo metadata --format-version 1 --no-deps |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
archive="$target_dir/servo/libintent_capi.a"
cc -O2 -std=c11 -DUSE_HD_SHIM -Iinclude -Iexamples/c examples/c/servo_loop.c "$archive" $native -o "$out/servo_loop"
strip -o "$out/servo_loop.stripped" "$out/servo_loop"
echo "archive   $(stat -c %s "$archive") bytes  $archive"
echo "linked    $(stat -c %s "$out/servo_loop") bytes"
echo "stripped  $(stat -c %s "$out/servo_loop.stripped") bytes"
size "$out/servo_loop.stripped"
