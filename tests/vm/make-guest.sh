#!/usr/bin/env bash
# Prepares the QEMU guest of the VM tests: downloads Debian's kernel package
# (never installed on the host), unpacks it and builds a small initramfs with
# busybox, the modules 9p-over-virtio, vivid (vivid test) and ehci-pci + uvcvideo
# (the emulated UVC webcam test) need, and tests/vm/guest-init.sh.  One initramfs
# serves both tests: the kernel command line says which modules to load.
# Everything is cached in CACHE_DIR; a cached guest is reused while the kernel
# package and guest-init.sh stay the same.
# Usage: make-guest.sh CACHE_DIR    Prints "KERNEL INITRD" on stdout; logs on stderr.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
cache=$1
mkdir -p "$cache"
log() { echo "make-guest: $*" >&2; }
die() { log "error: $*"; exit 1; }

# The kernel package: the one linux-image-amd64 depends on (the current
# Debian 12 kernel), else the newest one already cached (offline runs).
pkg=${NAE_VM_KERNEL_PKG:-}
if [[ -z $pkg ]]; then
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
        awk '$1 == "Depends:" && $2 ~ /^linux-image-[0-9]/ { print $2; exit }') || true
fi
if [[ -z $pkg ]]; then
  newest=$(ls -1 "$cache"/linux-image-*_amd64.deb 2>/dev/null | sort -V | tail -n1) || true
  [[ -n $newest ]] || die "cannot find the kernel package: apt-cache knows no linux-image-amd64 and $cache holds none (run apt-get update, or set NAE_VM_KERNEL_PKG)"
  pkg=$(basename "$newest"); pkg=${pkg%%_*}
fi
kver=${pkg#linux-image-}

exec 9>"$cache/lock"
flock 9   # two build trees may prepare the guest at once

hash=$(cat "$here/guest-init.sh" "$here/make-guest.sh" | sha256sum | cut -c1-12)
kernel=$cache/vmlinuz-$kver
initrd=$cache/initrd-$kver-$hash.cpio.gz
if [[ -s $kernel && -s $initrd ]]; then
  echo "$kernel $initrd"
  exit 0
fi

deb=$(ls -1 "$cache/${pkg}"_*_amd64.deb 2>/dev/null | sort -V | tail -n1) || true
if [[ -z $deb ]]; then
  log "downloading $pkg"
  if (cd "$cache" && apt-get download "$pkg" >&2); then
    deb=$(ls -1 "$cache/${pkg}"_*_amd64.deb | sort -V | tail -n1)
    # Older kernels are no longer needed; keep the cache at one package.
    find "$cache" -maxdepth 1 -name 'linux-image-*_amd64.deb' ! -name "$(basename "$deb")" -delete
    find "$cache" -maxdepth 1 \( -name 'vmlinuz-*' -o -name 'initrd-*' \) ! -name "*-$kver*" -delete
  else
    # Offline, or the mirror dropped it: an older cached kernel does as well.
    deb=$(ls -1 "$cache"/linux-image-*_amd64.deb 2>/dev/null | sort -V | tail -n1) || true
    [[ -n $deb ]] || die "apt-get download $pkg failed and no kernel package is cached in $cache"
    pkg=$(basename "$deb"); pkg=${pkg%%_*}
    log "apt-get download failed; using the cached $pkg"
    kver=${pkg#linux-image-}
    kernel=$cache/vmlinuz-$kver
    initrd=$cache/initrd-$kver-$hash.cpio.gz
    if [[ -s $kernel && -s $initrd ]]; then
      echo "$kernel $initrd"
      exit 0
    fi
  fi
fi

work=$(mktemp -d "$cache/work.XXXXXX")
trap 'rm -rf "$work"' EXIT
log "unpacking $(basename "$deb")"
dpkg-deb -x "$deb" "$work/pkg"
moddir=lib/modules/$kver
# Debian 13's packages (merged /usr) keep the modules in usr/lib/modules.
base=$work/pkg
[[ -d $base/usr/$moddir ]] && base=$work/pkg/usr
[[ -f $work/pkg/boot/vmlinuz-$kver && -d $base/$moddir ]] || die "$deb holds no kernel $kver"
depmod -b "$base" "$kver"

# The wanted modules and everything they depend on, from modules.dep.
wanted=(virtio_pci 9pnet_virtio 9p vivid ehci-pci uvcvideo)
mapfile -t files < <(
  for m in "${wanted[@]}"; do
    # Built into the kernel (virtio_pci in Debian 13's): nothing to load.
    grep -qE "(^|/)${m//-/[-_]}\.ko$" "$base/$moddir/modules.builtin" 2>/dev/null && continue
    line=$(grep -E "(^|/)${m}\.ko(\.[a-z]+)?:" "$base/$moddir/modules.dep") ||
      { echo "MISSING $m"; continue; }
    tr ' ' '\n' <<<"${line/:/}"
  done | sed '/^$/d' | sort -u)
[[ ${files[*]} != *MISSING* ]] || die "modules missing from $kver: $(printf '%s\n' "${files[@]}" | sed -n 's/^MISSING //p' | tr '\n' ' ')"

root=$work/root
mkdir -p "$root"/{bin,dev,proc,sys,host,"$moddir"}
for f in "${files[@]}"; do
  install -D -m 0644 "$base/$moddir/$f" "$root/$moddir/$f"
  # Debian 13's modules are xz-compressed; busybox's modprobe wants them plain.
  [[ $f != *.xz ]] || xz -d "$root/$moddir/$f"
done
cp "$base/$moddir"/modules.{order,builtin} "$root/$moddir/" 2>/dev/null || true
sed -i 's/\.ko\.xz$/.ko/' "$root/$moddir/modules.order" 2>/dev/null || true
depmod -b "$root" "$kver"
install -m 0755 "$(command -v busybox)" "$root/bin/busybox"
install -m 0755 "$here/guest-init.sh" "$root/init"
log "initramfs: ${#files[@]} modules ($(du -sh "$root" | cut -f1))"

(cd "$root" && find . -print0 | cpio --null -o -H newc --quiet | gzip -1) >"$work/initrd"
cp "$work/pkg/boot/vmlinuz-$kver" "$work/vmlinuz"
find "$cache" -maxdepth 1 -name "initrd-$kver-*" -delete
mv "$work/vmlinuz" "$kernel"
mv "$work/initrd" "$initrd"
echo "$kernel $initrd"
