#!/bin/sh
# Runs inside the QEMU guest (chroot of the host root, see guest-init.sh) with
# nae-uvc-cam on the emulated EHCI bus: uvc_check.py finds the uvcvideo node,
# lists its controls and runs v4l2src ! noiseawareae; the results go to
# $NAE_VM_OUT/uvc-results.json for the host-side verdict (run-uvc.sh).
. "$(dirname "$0")/guest-common.sh"

echo "guest: kernel $(uname -r), build tree $NAE_BUILD_DIR"
add_nae_plugin
check "noiseawareae on uvcvideo (nae-uvc-cam)" /usr/bin/python3 -u "$here/uvc_check.py" guest "$NAE_VM_OUT"
echo "guest: $((n - failed)) of $n checks passed"
[ $failed = 0 ]
