#!/bin/sh
# Runs inside the QEMU guest (chroot of the host root, see guest-init.sh), with
# vivid's capture node at /dev/video0.  Prints one "ok"/"not ok" line per check
# and exits non-zero when any failed.  NAE_BUILD_DIR: the meson build tree.
dev=/dev/video0
. "$(dirname "$0")/guest-common.sh"

echo "guest: kernel $(uname -r), build tree $NAE_BUILD_DIR"
[ -c $dev ] || { echo "not ok - $dev missing (vivid did not load)"; exit 1; }

check "v4l2-ctl sees vivid" sh -c "v4l2-ctl -d $dev --info --list-ctrls | grep -E 'Driver name|brightness|gain'"
check "v4l2src streams vivid" gst-launch-1.0 -q v4l2src device=$dev num-buffers=10 \
  ! video/x-raw,format=GRAY8,width=320,height=180,framerate=30/1 ! fakesink
add_nae_plugin
check "noiseawareae on vivid (control and error paths)" \
  /usr/bin/python3 -u "$here/vivid_check.py" \
  control missing-control out-of-range wrong-type

echo "guest: $((n - failed)) of $n checks passed"
[ $failed = 0 ]
