#!/bin/sh
# Sourced by the guest scripts (guest-tests.sh: vivid; guest-uvc.sh: the emulated
# UVC webcam): check(), and a GStreamer registry with only the plugins the tests
# use (a full registry scan takes seconds under TCG).  NAE_BUILD_DIR: the build tree.
here=$(cd "$(dirname "$0")" && pwd)
failed=0
n=0
check() {  # check NAME COMMAND...: runs COMMAND, shows its output indented
  name=$1
  shift
  n=$((n + 1))
  echo "# $n: $name"
  t0=$(date +%s.%N)
  { "$@" 2>&1; echo $? >"$TMPDIR/rc"; } | sed 's/^/    /'
  rc=$(cat "$TMPDIR/rc")
  t1=$(date +%s.%N)
  secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
  if [ "$rc" = 0 ]; then
    echo "ok $n - $name (${secs} s)"
  else
    echo "not ok $n - $name (exit $rc, ${secs} s)"
    failed=$((failed + 1))
  fi
}

plugins=$TMPDIR/gst-plugins
mkdir -p "$plugins"
for dir in /usr/lib/x86_64-linux-gnu/gstreamer-1.0 /usr/lib64/gstreamer-1.0 /usr/lib/gstreamer-1.0; do
  [ -f "$dir/libgstcoreelements.so" ] || continue
  for p in coreelements video4linux2 videoconvertscale; do
    ln -sf "$dir/libgst$p.so" "$plugins/"
  done
  break
done
export GST_PLUGIN_SYSTEM_PATH_1_0="$plugins"
export GST_REGISTRY_1_0="$TMPDIR/gst-registry.bin" GST_REGISTRY_FORK=no
export GST_DEBUG="${GST_DEBUG:-*:1}"

# The project's noiseawareae plugin (not camsim, which links OpenCV): the
# registry scan then loads it in the process that uses it (GST_REGISTRY_FORK=no), once.
add_nae_plugin() {
  ln -sf "$NAE_BUILD_DIR/gst/libgstnoiseawareae.so" "$plugins/"
}
