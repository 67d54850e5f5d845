#!/usr/bin/env bash
# A newcomer's machine has neither llvm-symbolizer nor libc6-dbg, so sanitizer
# reports there name no function inside GLib or the dynamic loader.  This runs
# a GStreamer test (fresh registry, so GLib's quark block is reallocated and
# its first one dropped, see lsan.supp) under the suites' environment with the
# external symbolizer disabled and, where libc6-dbg's files exist, those hidden
# in a private mount namespace (root and unshare -m needed for that; skipped,
# exit 77, when they are there and cannot be hidden).  It fails unless
# LeakSanitizer found that block and lsan.supp suppressed it.
# Usage: check-unsymbolized.sh GST_TEST_EXE PLUGIN_DIR
set -uo pipefail
exe=$1 plugin_dir=$2
has_debug_files() { [[ -n $(find /usr/lib/debug -type f -print -quit 2>/dev/null) ]]; }
if [[ -z ${NAE_IN_UNSHARE:-} ]] && has_debug_files; then
  if [[ $(id -u) -ne 0 ]] || ! unshare -m true 2>/dev/null; then
    echo "skip: /usr/lib/debug has debug symbols, and hiding them needs root and unshare -m"; exit 77
  fi
  # unshare makes the new namespace's mounts private: nothing here reaches the host.
  NAE_IN_UNSHARE=1 exec unshare -m "$0" "$@"
fi
empty=$(mktemp -d) log=$(mktemp) registry=$(mktemp -u --suffix=.bin)
trap 'rm -rf "$empty" "$log" "$registry"' EXIT
[[ -n ${NAE_IN_UNSHARE:-} ]] && mount --bind "$empty" /usr/lib/debug
# One quick test case: the registry scan at start-up is what allocates the block;
# the suite's own cases are the gst suites' business.  An empty
# external_symbolizer_path switches llvm-symbolizer off (a later flag wins).
ASAN_OPTIONS=${ASAN_OPTIONS:-fast_unwind_on_malloc=0:malloc_context_size=10}:detect_leaks=1:external_symbolizer_path= \
ASAN_SYMBOLIZER_PATH= \
LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$(dirname "$0")/lsan.supp}:print_suppressions=1 \
GST_REGISTRY=$registry GST_REGISTRY_UPDATE=yes GST_REGISTRY_FORK=no GST_PLUGIN_PATH=$plugin_dir \
  "$exe" --gtest_filter='CamSimSrc.HarnessPullsTimestampedFrames' >"$log" 2>&1
rc=$?
if [[ $rc -eq 0 ]] && grep -qE '^ +[0-9]+ +16384 ' "$log"; then
  echo "ok: exit 0, the 16 KB loader-time block was suppressed without symbols:"
  sed -n '/Suppressions used/,/^---/p' "$log"
  exit 0
fi
echo "FAIL: exit $rc; expected exit 0 and a suppressed 16384-byte block; output:"
sed 's/^/    /' "$log" | tail -n 60
exit 1
