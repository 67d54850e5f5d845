#!/usr/bin/env bash
# Runs sanitizer_canary under the environment the sanitized suites get (the
# same ASAN/LSAN/UBSAN_OPTIONS and suppressions, from scripts/test) and
# asserts that each deliberate error is reported and fails its process, and
# that the clean mode passes.  Usage: check-canary.sh CANARY_EXE [ub]
# ("ub": the build has UndefinedBehaviorSanitizer too).
set -uo pipefail
exe=$1
with_ub=${2:-}
failed=0
log=$(mktemp)
trap 'rm -f "$log"' EXIT

expect() {  # mode, pattern the report must contain
  local mode=$1 pattern=$2 rc
  "$exe" "$mode" >"$log" 2>&1
  rc=$?
  if [[ $rc -ne 0 ]] && grep -q -- "$pattern" "$log"; then
    echo "ok   $mode: exit $rc, reported ($pattern)"
  else
    echo "FAIL $mode: exit $rc, expected a failing exit and \"$pattern\"; output:"
    sed 's/^/    /' "$log"
    failed=1
  fi
}

echo "ASAN_OPTIONS=${ASAN_OPTIONS:-} LSAN_OPTIONS=${LSAN_OPTIONS:-} UBSAN_OPTIONS=${UBSAN_OPTIONS:-}"
# Leak checking must be on, and the suppressions must not hide a leak from our code.
expect leak "ERROR: LeakSanitizer: detected memory leaks"
grep -q nae_canary_leak "$log" || { echo "FAIL leak: the report does not name nae_canary_leak"; failed=1; }
expect overflow "ERROR: AddressSanitizer: heap-buffer-overflow"
# UBSan must stop the process (halt_on_error), not just print.
[[ $with_ub == ub ]] && expect ub "runtime error: signed integer overflow"

if "$exe" clean >"$log" 2>&1; then
  echo "ok   clean: exit 0"
else
  echo "FAIL clean: exit $?; output:"; sed 's/^/    /' "$log"; failed=1
fi
exit $failed
