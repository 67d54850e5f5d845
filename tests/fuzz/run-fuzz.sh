#!/usr/bin/env bash
# One bounded libFuzzer session, as a meson test (suite fuzz):
#   run-fuzz.sh FUZZER SEED_CORPUS_DIR WORK_DIR
# Runs for NAE_FUZZ_SECONDS (default 20) from the committed seed corpus; new
# inputs go to WORK_DIR/corpus (the repository's corpus is only read), crash
# inputs to WORK_DIR/artifacts.  Fails on any crash, sanitizer report, leak,
# timeout (-timeout) or abort of a target's finiteness checks.  Prints the
# execution count and rate (libFuzzer's final stats).
set -uo pipefail
exe=$1 seeds=$2 work=$3
seconds=${NAE_FUZZ_SECONDS:-20}
mkdir -p "$work/corpus" "$work/artifacts"
log="$work/fuzz.log"
"$exe" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 -max_len=4096 \
  -print_final_stats=1 -artifact_prefix="$work/artifacts/" \
  "$work/corpus" "$seeds" >"$log" 2>&1
rc=$?
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
grep -E '^#[0-9]+ +(INITED|DONE)' "$log" | tail -2
echo "$(basename "$exe"): ${execs:-?} executions in ${seconds} s (${rate:-?}/s), exit $rc"
if [[ $rc -ne 0 ]] || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:' "$log"; then
  echo "FAILED: see $log; reproduce with: $exe $work/artifacts/<crash file>"
  tail -n 60 "$log"
  exit 1
fi
