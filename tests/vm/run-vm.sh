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
#              NAE_VM_GUEST_SCRIPT (script run in the guest instead of GUEST_SCRIPT),
#              NAE_VM_GUEST_ARG (one argument for the guest script, no spaces),
#              NAE_VM_ROOT (a root file system of its own, e.g. Debian 13's from
#                make-trixie-root.sh, instead of the host's: shared read-only; the
#                build tree, tests/vm and the results are then shared into it at
#                /nae/build, /nae/tests and /nae/out, and /run is a tmpfs).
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

guest_root=${NAE_VM_ROOT:-/}
if [[ $guest_root == / ]]; then
  run=${NAE_VM_GUEST_SCRIPT:-$guest_script} g_out=$out g_build=$build
  extra_shares=() g_mounts=
else
  [[ $guest_script == "$here"/* ]] || { echo "FAIL: with NAE_VM_ROOT the guest script must be in $here"; exit 1; }
  run=/nae/tests/${guest_script#"$here"/} g_out=/nae/out g_build=/nae/build
  extra_shares=(-virtfs "local,path=$build,mount_tag=naebuild,security_model=none,readonly=on"
                -virtfs "local,path=$here,mount_tag=naetests,security_model=none,readonly=on")
  g_mounts="nae_mounts=naebuild:/nae/build,naetests:/nae/tests nae_tmpfs=/run"
fi
g_arg=${NAE_VM_GUEST_ARG:+nae_arg=$NAE_VM_GUEST_ARG}

start=$(date +%s.%N)
read -r kernel initrd < <(bash "$here/make-guest.sh" "$cache") || true
[[ -n ${initrd:-} ]] || { echo "FAIL: could not prepare the guest (see make-guest messages above)"; exit 1; }
prepared=$(date +%s.%N)

rm -rf "$out"
mkdir -p "$out"
console=$out/console.log
# /dev/kvm boots were seen to hang on these machines: software emulation only.
# thread=single: with multi-threaded TCG, Debian 13's 6.12 kernel hit "Oops: int3" in
# sched_clock_cpu during boot in about 1 of 6 runs (QEMU 7.2 racing the kernel's
# cross-CPU text patching); one TCG thread runs both vCPUs in turn.
set +e
timeout --kill-after=10 "$timeout_s" qemu-system-x86_64 \
  -accel tcg,thread=single -m 1024 -smp 2 -nodefaults -no-reboot \
  -display none -monitor none -serial "file:$console" \
  -kernel "$kernel" -initrd "$initrd" \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 nae_run=$run nae_out=$g_out nae_build=$g_build nae_load=$modules $g_mounts $g_arg" \
  -virtfs "local,path=$guest_root,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap" \
  -virtfs "local,path=$out,mount_tag=naeout,security_model=none" \
  "${extra_shares[@]}" \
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
