#!/usr/bin/env bash
# A newcomer's machine has neither llvm-symbolizer nor libc6-dbg, so sanitizer
# reports there name no function inside GLib or the dynamic loader.  This runs
# a GStreamer test (fresh registry, so GLib's quark block is reallocated and
# its first one dropped, see lsan.supp) under the suites' environment with both
# hidden in a private mount namespace, and fails unless LeakSanitizer found that
# block and lsan.supp suppressed it.  Needs root (unshare -m); exits 77 (skip)
# without it.  Usage: check-unsymbolized.sh GST_TEST_EXE PLUGIN_DIR
set -uo pipefail
exe=$1 plugin_dir=$2
if [[ -z ${NAE_IN_UNSHARE:-} ]]; then
  if [[ $(id -u) -ne 0 ]] || ! unshare -m true 2>/dev/null; then
    echo "skip: needs root and unshare -m for a private mount namespace"; exit 77
  fi
  # unshare makes the new namespace's mounts private: nothing here reaches the host.
  NAE_IN_UNSHARE=1 exec unshare -m "$0" "$@"
fi
empty=$(mktemp -d) log=$(mktemp) registry=$(mktemp -u --suffix=.bin)
trap 'rm -rf "$empty" "$log" "$registry"' EXIT
for s in /usr/lib/llvm-*/bin/llvm-symbolizer; do
  [[ -e $s ]] && mount --bind /dev/null "$s"
done
[[ -d /usr/lib/debug ]] && mount --bind "$empty" /usr/lib/debug
# One quick test case: the registry scan at start-up is what allocates the block;
# the suite's own cases are the gst suites' business.
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:fast_unwind_on_malloc=0:malloc_context_size=10}:detect_leaks=1 \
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
