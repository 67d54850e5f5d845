#!/usr/bin/env bash
# Integration test on real libcamera (issue 16): libcamerasrc ! noiseawareae in a
# Debian 13 root (make-trixie-root.sh: debootstrap, cached; the plugin built in
# it), on nae-uvc-cam behind the real uvcvideo driver, as run-uvc.sh.  Two guest
# boots, each with a fresh camera: libcamera 0.4.0 (Debian 13), then 0.7.1
# (trixie-backports); each judged on the host (libcamera_check.py verify) from
# the camera's log and the ground truth stamped into the frames.
# Usage: run-libcamera.sh BUILD_DIR    Exit: 0 pass, 1 fail, 77 skip.
# Environment: as run-vm.sh (NAE_VM_CACHE holds the root too); NAE_TRIXIE_SEED
#   (make-trixie-root.sh); NAE_LIBCAMERA_VERSIONS (default "0.4 0.7").
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd -P)
build=$(cd "${1:?usage: run-libcamera.sh BUILD_DIR}" && pwd -P)
cam=$build/src/tools/nae-uvc-cam
if [[ ! -x $cam ]]; then
  # Installed but not built: a tree configured before the library came (a skip would hide it).
  if pkg-config --exists libusbredirparser-0.5 2>/dev/null; then
    echo "FAIL: nae-uvc-cam not built although libusbredirparser is installed: reconfigure ($build)"; exit 1
  fi
  echo "SKIP: nae-uvc-cam not built (install libusbredirparser-dev, e.g. scripts/deps vm, and reconfigure)"; exit 77
fi
[[ -x $build/src/tools/nae-sim ]] || { echo "FAIL: nae-sim not built"; exit 1; }
command -v debootstrap >/dev/null || { echo "SKIP: debootstrap not found (install debootstrap, e.g. scripts/deps vm)"; exit 77; }
[[ $(id -u) == 0 ]] || { echo "SKIP: making the Debian 13 root needs root (debootstrap, chroot)"; exit 77; }
cache=${NAE_VM_CACHE:-${XDG_CACHE_HOME:-${HOME:-/tmp}/.cache}/noiseawareae/vm}
work=$build/tests/vm
mkdir -p "$work"
start=$SECONDS

read -r root kpkg < <(bash "$here/make-trixie-root.sh" "$cache" "$src" "$build") || true
[[ -n ${kpkg:-} ]] || { echo "FAIL: could not prepare the Debian 13 root (messages above)"; exit 1; }
echo "libcamera: Debian 13 root and plugin ready in $((SECONDS - start)) s ($root)"

. "$here/uvc-camera.sh"
failed=()
for version in ${NAE_LIBCAMERA_VERSIONS:-0.4 0.7}; do
  t0=$SECONDS
  name=libcamera-$version
  sock=$work/$name-cam.sock camlog=$work/$name-cam.jsonl camerr=$work/$name-cam.stderr
  start_camera "$cam" "$sock" "$camlog" "$camerr" || { failed+=("$version"); continue; }
  read -r -a usb < <(usb_redir_args "$sock")
  set +e
  NAE_VM_ROOT=$root NAE_VM_GUEST_ARG=$version NAE_VM_KERNEL_PKG=$kpkg \
    bash "$here/run-vm.sh" "$build" "$name" "$here/guest-libcamera.sh" ehci_pci,uvcvideo "${usb[@]}"
  vm_rc=$?
  stop_camera
  set -e
  sed 's/^/camera: /' "$camerr"
  ((vm_rc != 77)) || exit 77
  ((cam_rc == 0)) || echo "FAIL: nae-uvc-cam exited with $cam_rc"
  results=$work/$name-run/libcamera-results.json
  verdict=1
  if [[ -f $results ]]; then
    /usr/bin/python3 "$here/libcamera_check.py" verify "$version" "$camlog" "$results" "$build" && verdict=0
  else
    echo "FAIL: the guest wrote no $results"
  fi
  echo "libcamera $version: camera + VM + verdict took $((SECONDS - t0)) s"
  ((vm_rc == 0 && cam_rc == 0 && verdict == 0)) || { echo "FAIL ($version): vm $vm_rc, camera $cam_rc, verdict $verdict"; failed+=("$version"); }
done
echo "libcamera: whole test took $((SECONDS - start)) s"
((${#failed[@]} == 0)) && { echo "libcamera: PASS"; exit 0; }
echo "FAIL: libcamera ${failed[*]}"
exit 1
