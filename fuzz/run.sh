#!/usr/bin/env bash
# Runs every fuzz target for SECONDS seconds (default 60), one after the other,
# with corpora seeded from the shared sample files, tests/data/*.mcap and the
# tiny seeds in fuzz/seeds/. Needs the nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). Usage:
#   fuzz/run.sh SECONDS [TARGET...]
# Environment: JOBS=N runs N targets at a time (default 1); FUZZ_SHARED
# overrides the sample-data folder (default ../shared/data/mcap next to the
# repository). Corpora live in fuzz/corpus/ (ignored by git), crashes in
# fuzz/artifacts/. Exits non-zero if any target found a crash.
set -euo pipefail
cd "$(dirname "$0")"
SECONDS_PER_TARGET="${1:-60}"
shift || true
ALL=(model_json scene_json mcap_read cdr_decode recognizer arbiter live_decode servo_step)
TARGETS=("${@:-${ALL[@]}}")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL[@]}")
JOBS="${JOBS:-1}"
SHARED="${FUZZ_SHARED:-$(cd .. && pwd)/../shared/data/mcap}"

seed() {
    local target="$1" dir="corpus/$1"
    mkdir -p "$dir"
    case "$target" in
        model_json) cp seeds/model/*.json "$dir"/ ;;
        scene_json) cp seeds/scene/*.json "$dir"/ ;;
        mcap_read)
            if [ -d "$SHARED" ]; then
                find "$SHARED" -name '*.mcap' -size -200k -exec cp {} "$dir"/ \;
            else
                echo "note: $SHARED not found; mcap_read starts from tests/data/*.mcap only"
            fi
            cp ../tests/data/*.mcap "$dir"/ ;;
        cdr_decode|live_decode) cp seeds/cdr/*.bin "$dir"/ ;;
        *) ;;
    esac
}

cargo +nightly fuzz build
status=0
run_one() {
    local t="$1"
    seed "$t"
    mkdir -p "artifacts/$t"
    local log="artifacts/$t/last-run.log"
    # MCAP inputs up to 64 KiB (bigger seeds are cut, which is a test in
    # itself); every execution of that target reads the file five times.
    local max_len=4096
    [ "$t" = mcap_read ] && max_len=65536
    if cargo +nightly fuzz run "$t" "corpus/$t" -- \
        -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -max_len="$max_len" \
        -print_final_stats=1 >"$log" 2>&1; then
        local execs
        execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
        echo "$t: ok, ${execs:-?} executions in ${SECONDS_PER_TARGET} s, corpus $(ls "corpus/$t" | wc -l) files"
    else
        echo "$t: FAILED (see fuzz/$log and fuzz/artifacts/$t/)"
        tail -n 30 "$log"
        return 1
    fi
}
running=0
pids=()
for t in "${TARGETS[@]}"; do
    run_one "$t" & pids+=($!)
    running=$((running + 1))
    if [ "$running" -ge "$JOBS" ]; then
        wait "${pids[0]}" || status=1
        pids=("${pids[@]:1}")
        running=$((running - 1))
    fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
