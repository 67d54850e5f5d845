#!/bin/sh
# Runs inside the QEMU guest in the Debian 13 root (make-trixie-root.sh; see
# guest-init.sh and run-vm.sh NAE_VM_ROOT) with nae-uvc-cam on the emulated EHCI
# bus: starts udev (libcamera lists only devices udev has initialised), picks the
# libcamerasrc of libcamera VERSION (0.4: Debian 13's; 0.7: trixie-backports',
# unpacked in /opt) and the plugin built in the root, and runs libcamera_check.py.
# Usage: guest-libcamera.sh VERSION    Results: $NAE_VM_OUT/libcamera-results.json
. "$(dirname "$0")/guest-common.sh"
version=${1:?usage: guest-libcamera.sh 0.4|0.7}

case $version in
  0.4) lib=/usr/lib/x86_64-linux-gnu/gstreamer-1.0/libgstlibcamera.so ;;
  0.7) lib=/opt/libcamera-0.7.1/gstreamer-1.0/libgstlibcamera.so ;;
  *) echo "guest: unknown libcamera version $version"; exit 2 ;;
esac
ln -sf "$lib" "$plugins/"
ln -sf "$NAE_BUILD_DIR/tests/vm/trixie-build/gst/libgstnoiseawareae.so" "$plugins/"
echo "guest: kernel $(uname -r), $(. /etc/os-release; echo "$PRETTY_NAME"), libcamerasrc $lib"

t0=$(date +%s.%N)
export SYSTEMD_IGNORE_CHROOT=1  # udevadm trigger, too, does nothing in a chroot otherwise
/usr/lib/systemd/systemd-udevd --daemon
udevadm trigger
udevadm settle --timeout=30
echo "guest: udev ready in $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s"
export LIBCAMERA_LOG_LEVELS="${LIBCAMERA_LOG_LEVELS:-*:WARN}"
# libcamerasrc reports controls the camera lacks only as GStreamer warnings (default category).
export GST_DEBUG="*:1,default:2,libcamerasrc:2"
check "noiseawareae on libcamerasrc $version (nae-uvc-cam)" \
  /usr/bin/python3 -u "$here/libcamera_check.py" guest "$NAE_VM_OUT" "$version"
echo "guest: $((n - failed)) of $n checks passed"
[ $failed = 0 ]
