#!/usr/bin/env bash
# Integration tests on real V4L2 drivers: boots Debian's kernel under QEMU
# (TCG), loads the modules named (vivid; or ehci-pci + uvcvideo for a USB camera
# given by extra QEMU arguments), and runs GUEST_SCRIPT in a chroot of the host's
# root file system (9p, read-only), so the host's GStreamer, v4l2-ctl and the
# project's build tree are used unchanged.  Results: BUILD_DIR/tests/vm/NAME-run.
# Usage: run-vm.sh BUILD_DIR NAME GUEST_SCRIPT MODULES [QEMU_ARG...]
#   MODULES: comma-separated, parameters after colons (vivid:n_devs=1:node_types=0x1)
# Exit: 0 pass, 1 fail, 77 skip (only when QEMU or the guest tools are missing).
# Environment: NAE_VM_CACHE (download cache), NAE_VM_TIMEOUT (s, default 240),
#              NAE_VM_KERNEL_PKG (kernel package name override),
#              NAE_VM_GUEST_SCRIPT (script run in the guest instead of GUEST_SCRIPT).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
(($# >= 4)) || { echo "usage: run-vm.sh BUILD_DIR NAME GUEST_SCRIPT MODULES [QEMU_ARG...]"; exit 1; }
build=$1 name=$2 guest_script=$3 modules=$4
shift 4
[[ -n $build && -d $build ]] || { echo "FAIL: no build dir (argument or NAE_BUILD_DIR)"; exit 1; }
build=$(cd "$build" && pwd -P)
cache=${NAE_VM_CACHE:-${XDG_CACHE_HOME:-${HOME:-/tmp}/.cache}/noiseawareae/vm}
timeout_s=${NAE_VM_TIMEOUT:-240}

for tool in qemu-system-x86_64:qemu-system-x86 busybox:busybox-static cpio:cpio depmod:kmod; do
  command -v "${tool%%:*}" >/dev/null ||
    { echo "SKIP: ${tool%%:*} not found (install ${tool#*:}, e.g. scripts/deps vm)"; exit 77; }
done
[[ $(LC_ALL=C ldd "$(command -v busybox)" 2>&1) == *"not a dynamic"* ]] ||
  { echo "SKIP: busybox is not the static build (install busybox-static)"; exit 77; }
qemu-system-x86_64 -version >/dev/null 2>&1 ||
  { echo "SKIP: qemu-system-x86_64 does not run"; exit 77; }

out=$build/tests/vm/$name-run
guest_script=$(cd "$(dirname "$guest_script")" && pwd)/$(basename "$guest_script")
case "$build$here$guest_script$modules" in
  *[[:space:]]*) echo "FAIL: paths with spaces cannot go on the kernel command line"; exit 1 ;;
esac

start=$(date +%s.%N)
read -r kernel initrd < <(bash "$here/make-guest.sh" "$cache") || true
[[ -n ${initrd:-} ]] || { echo "FAIL: could not prepare the guest (see make-guest messages above)"; exit 1; }
prepared=$(date +%s.%N)

rm -rf "$out"
mkdir -p "$out"
console=$out/console.log
# /dev/kvm boots were seen to hang on these machines: software emulation only.
set +e
timeout --kill-after=10 "$timeout_s" qemu-system-x86_64 \
  -accel tcg -m 1024 -smp 2 -nodefaults -no-reboot \
  -display none -monitor none -serial "file:$console" \
  -kernel "$kernel" -initrd "$initrd" \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 nae_run=${NAE_VM_GUEST_SCRIPT:-$guest_script} nae_out=$out nae_build=$build nae_load=$modules" \
  -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
  -virtfs "local,path=$out,mount_tag=naeout,security_model=none" \
  "$@" </dev/null
qrc=$?
set -e
end=$(date +%s.%N)

tr -d '\r' <"$console" 2>/dev/null || true
awk -v a="$start" -v b="$prepared" -v c="$end" \
  'BEGIN { printf "vm: guest prepared in %.1f s, booted and ran in %.1f s\n", b - a, c - b }'
if ((qrc == 124 || qrc == 137)); then
  echo "FAIL: the guest did not finish within ${timeout_s} s"
  exit 1
fi
((qrc == 0)) || { echo "FAIL: qemu-system-x86_64 exited with $qrc"; exit 1; }
[[ -f $out/exit-status ]] || { echo "FAIL: the guest wrote no exit status"; exit 1; }
rc=$(cat "$out/exit-status")
if [[ $rc == 0 ]]; then
  echo "vm: PASS"
  exit 0
fi
echo "FAIL: guest tests exited with $rc"
exit 1
