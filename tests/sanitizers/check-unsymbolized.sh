#!/usr/bin/env bash
# A newcomer's machine has neither llvm-symbolizer nor libc6-dbg, so sanitizer
# reports there name no function inside GLib or the dynamic loader.  This runs,
# with the external symbolizer disabled and, where libc6-dbg's files exist, those
# hidden in a private mount namespace (root and unshare -m needed for that;
# skipped, exit 77, when they are there and cannot be hidden):
#  1. QUARK_PROBE, which makes GLib drop its first 16 KB quark block (see
#     lsan.supp), without suppressions: it must fail with that block reported
#     and no loader function named (so the symbols really are gone);
#  2. the same with lsan.supp: it must pass with the block listed as suppressed;
#  3. one GStreamer test case on a fresh registry with lsan.supp: it must pass.
#     Whether its registry scan crosses 2048 quarks depends on the plugins the
#     machine has, which is why 1 and 2 use the probe.
# Usage: check-unsymbolized.sh QUARK_PROBE GST_TEST_EXE PLUGIN_DIR
set -uo pipefail
probe=$1 exe=$2 plugin_dir=$3
has_debug_files() { [[ -n $(find /usr/lib/debug -type f -print -quit 2>/dev/null) ]]; }
if [[ -z ${NAE_IN_UNSHARE:-} ]] && has_debug_files; then
  if [[ $(id -u) -ne 0 ]] || ! unshare -m true 2>/dev/null; then
    echo "skip: /usr/lib/debug has debug symbols, and hiding them needs root and unshare -m"; exit 77
  fi
  # unshare makes the new namespace's mounts private: nothing here reaches the host.
  NAE_IN_UNSHARE=1 exec unshare -m "$0" "$@"
fi
empty=$(mktemp -d) log=$(mktemp) registry=$(mktemp -u --suffix=.bin) no_supp=$(mktemp)
trap 'rm -rf "$empty" "$log" "$registry" "$no_supp"' EXIT
[[ -n ${NAE_IN_UNSHARE:-} ]] && mount --bind "$empty" /usr/lib/debug
supp=$(dirname "$0")/lsan.supp
fail() { echo "FAIL: $1; output:"; sed 's/^/    /' "$log" | tail -n 60; exit 1; }

# An empty external_symbolizer_path switches llvm-symbolizer off (a later flag wins).
run_unsymbolized() {  # SUPPRESSIONS_FILE COMMAND...
  local supp_file=$1; shift
  ASAN_OPTIONS=${ASAN_OPTIONS:-fast_unwind_on_malloc=0:malloc_context_size=10}:detect_leaks=1:external_symbolizer_path= \
  ASAN_SYMBOLIZER_PATH= \
  LSAN_OPTIONS=suppressions=$supp_file:print_suppressions=1 \
  GST_REGISTRY=$registry GST_REGISTRY_UPDATE=yes GST_REGISTRY_FORK=no GST_PLUGIN_PATH=$plugin_dir \
    "$@" >"$log" 2>&1
}

run_unsymbolized "$no_supp" "$probe"; rc=$?
[[ $rc -ne 0 ]] || fail "the quark probe passed without suppressions: no dropped block to test with"
grep -q 'Direct leak of 16384 byte(s) in 1 object(s)' "$log" ||
  fail "the quark probe failed (exit $rc) without reporting the 16384-byte block"
grep -q '_dl_init' "$log" && fail "the loader frame has a name: the symbols were not hidden"
grep -q 'ld-linux' "$log" || fail "the leak's stack has no loader frame"

run_unsymbolized "$supp" "$probe"; rc=$?
[[ $rc -eq 0 ]] && grep -qE '^ +1 +16384 ' "$log" ||
  fail "exit $rc with lsan.supp; expected exit 0 and the 16384-byte block suppressed"
echo "ok: the 16 KB loader-time block is reported without symbols and lsan.supp suppresses it:"
sed -n '/Suppressions used/,/^---/p' "$log"

# One quick case: the registry scan at start-up is what may drop the block.
run_unsymbolized "$supp" "$exe" --gtest_filter='CamSimSrc.HarnessPullsTimestampedFrames'; rc=$?
[[ $rc -eq 0 ]] || fail "a GStreamer test case exited $rc without symbols, with lsan.supp"
echo "ok: a GStreamer test case passes without symbols$(grep -q 'Suppressions used' "$log" &&
  echo ", its suppressions:" || echo " (its registry scan dropped no block here)")"
sed -n '/Suppressions used/,/^---/p' "$log"
exit 0
