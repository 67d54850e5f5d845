#!/usr/bin/env bash
# Integration test on the real uvcvideo driver (issue 16): starts nae-uvc-cam (the
# emulated UVC webcam) on a unix socket, boots the VM guest (run-vm.sh) with it on
# an emulated EHCI controller through QEMU's usb-redir, runs guest-uvc.sh there,
# then judges on the host (uvc_check.py verify): the camera's log and the ground
# truth stamped into the frames against what the element believed, and the
# converged setting against nae-sim's sweep of the same scene.
# Usage: run-uvc.sh BUILD_DIR    Exit: 0 pass, 1 fail, 77 skip (as run-vm.sh).
# Environment: as run-vm.sh, plus NAE_UVC_UPSTREAM and NAE_UVC_DELAY (experiments, below).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "${1:?usage: run-uvc.sh BUILD_DIR}" && pwd -P)
cam=$build/src/tools/nae-uvc-cam
sim=$build/src/tools/nae-sim
if [[ ! -x $cam ]]; then
  # Installed but not built: a tree configured before the library came (a skip would hide it).
  if pkg-config --exists libusbredirparser-0.5 2>/dev/null; then
    echo "FAIL: nae-uvc-cam not built although libusbredirparser is installed: reconfigure ($build)"; exit 1
  fi
  echo "SKIP: nae-uvc-cam not built (install libusbredirparser-dev, e.g. scripts/deps vm, and reconfigure)"; exit 77
fi
[[ -x $sim ]] || { echo "FAIL: $sim not built"; exit 1; }
work=$build/tests/vm
mkdir -p "$work"
sock=$work/uvc-cam.sock
camlog=$work/uvc-cam.jsonl
start=$SECONDS

# Experiments: NAE_UVC_UPSTREAM (e.g. "queue") goes between v4l2src's caps and the
# element in the guest; NAE_UVC_DELAY sets the camera's delay (uvc_check.py).
printf '%s\n' "${NAE_UVC_UPSTREAM:-}" >"$work/uvc-upstream.txt"
. "$here/uvc-camera.sh"
start_camera "$cam" "$sock" "$camlog" "$work/uvc-cam.stderr" || exit 1
read -r -a usb < <(usb_redir_args "$sock")

set +e
bash "$here/run-vm.sh" "$build" uvc "$here/guest-uvc.sh" ehci_pci,uvcvideo "${usb[@]}"
vm_rc=$?
stop_camera
set -e
sed 's/^/camera: /' "$work/uvc-cam.stderr"
((vm_rc != 77)) || exit 77
((cam_rc == 0)) || echo "FAIL: nae-uvc-cam exited with $cam_rc"
results=$work/uvc-run/uvc-results.json
verdict=1
if [[ -f $results ]]; then
  /usr/bin/python3 "$here/uvc_check.py" verify "$camlog" "$results" "$build" && verdict=0
else
  echo "FAIL: the guest wrote no $results"
fi
echo "uvc: whole test took $((SECONDS - start)) s"
((vm_rc == 0 && cam_rc == 0 && verdict == 0)) && { echo "uvc: PASS"; exit 0; }
echo "FAIL: vm $vm_rc, camera $cam_rc, verdict $verdict"
exit 1
