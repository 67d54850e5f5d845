#!/bin/busybox sh
# /init of the VM test guest (see make-guest.sh and run-vm.sh).
# Loads 9p and the modules named by nae_load= on the kernel command line
# (comma-separated; module parameters after colons: vivid:n_devs=1:node_types=0x1),
# mounts the host's root read-only, chroots into it and runs the script named
# by nae_run= (with nae_arg= as its argument, if given); its exit status goes to
# nae_out/exit-status (a writable share) and the console.  The root is the share
# "hostroot": the host's / or, for the Debian 13 test, a root of its own
# (run-vm.sh NAE_VM_ROOT); nae_mounts= names more 9p shares (tag:path,...) and
# nae_tmpfs= more tmpfs mount points (/run for udev in a read-only root).
/bin/busybox --install -s /bin
export PATH=/bin:/sbin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev

finish() {
  echo "NAE-VM-EXIT $1"
  sync
  poweroff -f
}

for arg in $(cat /proc/cmdline); do
  case $arg in
    nae_run=*) run=${arg#nae_run=} ;;
    nae_out=*) out=${arg#nae_out=} ;;
    nae_build=*) build=${arg#nae_build=} ;;
    nae_load=*) load=${arg#nae_load=} ;;
    nae_arg=*) run_arg=${arg#nae_arg=} ;;
    nae_mounts=*) mounts=${arg#nae_mounts=} ;;
    nae_tmpfs=*) tmpfs=${arg#nae_tmpfs=} ;;
  esac
done
if [ -z "$run" ] || [ -z "$out" ] || [ -z "$build" ]; then
  echo "init: nae_run/nae_out/nae_build missing"
  finish 90
fi

builtin() {  # builtin MODULE: true if MODULE is built into this kernel (virtio_pci in 6.12)
  grep -qE "/($1|$(echo "$1" | tr _ -))\.ko\$" "/lib/modules/$(uname -r)/modules.builtin" 2>/dev/null
}
for m in virtio_pci 9pnet_virtio 9p; do
  builtin $m && continue
  modprobe $m || { echo "init: modprobe $m failed"; finish 91; }
done
for spec in $(echo "$load" | tr ',' ' '); do
  builtin "${spec%%:*}" && continue
  # shellcheck disable=SC2046  # the parameters are meant to split
  modprobe $(echo "$spec" | tr ':' ' ') || { echo "init: modprobe $spec failed"; finish 92; }
done

ninep=trans=virtio,version=9p2000.L,msize=262144
i=0
until mount -t 9p -o $ninep,ro,cache=loose hostroot /host 2>/dev/null; do
  i=$((i + 1))
  [ $i -lt 50 ] || { echo "init: cannot mount the host root over 9p"; finish 93; }
  sleep 0.1
done
mount -o bind /dev /host/dev
mount -o bind /proc /host/proc
mount -o bind /sys /host/sys
# A tmpfs on /tmp, unless it would hide the build tree.
case $build/ in
  /tmp/*) ;;
  *) mount -t tmpfs -o size=256m tmpfs /host/tmp ;;
esac
for dir in $(echo "$tmpfs" | tr ',' ' '); do
  mount -t tmpfs -o size=64m tmpfs "/host$dir" || { echo "init: cannot mount a tmpfs on $dir"; finish 95; }
done
mount -t 9p -o $ninep naeout "/host$out" || { echo "init: cannot mount the result share"; finish 94; }
for spec in $(echo "$mounts" | tr ',' ' '); do
  mount -t 9p -o $ninep,ro "${spec%%:*}" "/host${spec#*:}" ||
    { echo "init: cannot mount the share $spec"; finish 96; }
done

echo "init: guest ready after $(cut -d' ' -f1 /proc/uptime) s"
chroot /host /usr/bin/env -i PATH=/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin \
  HOME="$out/home" TMPDIR="$out/tmp" NAE_BUILD_DIR="$build" NAE_VM_OUT="$out" \
  /bin/sh -c "mkdir -p \"\$HOME\" \"\$TMPDIR\" && exec /bin/sh \"$run\" $run_arg" </dev/console >/dev/console 2>&1
rc=$?
echo $rc >"/host$out/exit-status"
umount "/host$out"
finish $rc
