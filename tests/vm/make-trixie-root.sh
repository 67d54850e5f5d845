#!/usr/bin/env bash
# Prepares the Debian 13 (trixie) root of the libcamera VM test (issue 16): a
# debootstrap'd tree with libcamera 0.4.0 (trixie) and GStreamer 1.26, plus
# libcamera 0.7.1 from trixie-backports next to it: the library (libcamera0.7,
# its own soname) installed, its libcamerasrc plugin unpacked into
# /opt/libcamera-0.7.1/gstreamer-1.0, so the guest picks a version by plugin path
# and the root is never changed between runs.  Then builds the project's plugin
# in the root (its GStreamer and compiler differ from Debian 12's).
# The root is cached in CACHE_DIR/trixie-root-HASH (HASH: the recipe below), made once
# under a lock; the plugin build goes to BUILD_DIR/tests/vm/trixie-build.
# Usage: make-trixie-root.sh CACHE_DIR SOURCE_DIR BUILD_DIR
#   Prints "ROOT KERNEL_PACKAGE" (Debian 13's kernel, its .deb in CACHE_DIR for
#   make-guest.sh) on stdout; logs and timings on stderr.  BUILD_DIR "-": the
#   root and the kernel only (scripts/test makes them while the host tree builds).
# Environment: NAE_TRIXIE_SEED: an existing trixie root to copy instead of running
#   debootstrap (development; the missing packages are then installed with apt-get).
set -euo pipefail

cache=$1 src=$(cd "$2" && pwd -P) build=$3
[[ $build == - ]] || build=$(cd "$build" && pwd -P)
mirror=http://deb.debian.org/debian
packages=(gstreamer1.0-libcamera libcamera-tools gstreamer1.0-tools gstreamer1.0-plugins-base
          v4l-utils udev meson ninja-build g++ pkg-config libgstreamer1.0-dev
          libgstreamer-plugins-base1.0-dev python3 python3-gi gir1.2-gstreamer-1.0)
log() { echo "make-trixie-root: $*" >&2; }
die() { log "error: $*"; exit 1; }
now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.0f", b - a }'; }
[[ $(id -u) == 0 ]] || die "needs root (debootstrap, chroot, bind mounts)"
command -v debootstrap >/dev/null || die "debootstrap not found (install it, e.g. scripts/deps vm)"

mkdir -p "$cache"

in_root() {  # in_root COMMAND...: runs COMMAND in the chroot with /proc, /dev, /sys
  local r=$1; shift
  mount -t proc proc "$r/proc"
  mount --bind /dev "$r/dev"
  mount -t sysfs sys "$r/sys"
  local rc=0
  chroot "$r" /usr/bin/env -i PATH=/usr/bin:/bin:/usr/sbin:/sbin HOME=/root \
    DEBIAN_FRONTEND=noninteractive LC_ALL=C.UTF-8 "$@" || rc=$?
  umount "$r/sys" "$r/dev" "$r/proc"
  return $rc
}

# A run killed inside in_root leaves /proc, /sys and the host's /dev mounted in the
# tree: unmount before deleting, and never delete across a mount (--one-file-system).
remove_tree() {
  findmnt -rn -o TARGET | awk -v p="$1/" 'index($0, p) == 1' | sort -r | xargs -r -n1 umount -l
  rm -rf --one-file-system "$1"
}

make_root() {
  local tmp=$root.tmp t0 old
  remove_tree "$tmp"
  for old in "$cache"/trixie-root-*; do
    if [[ -d $old && $old != "$root" ]]; then remove_tree "$old"; fi
  done
  t0=$(now)
  if [[ -n ${NAE_TRIXIE_SEED:-} ]]; then
    log "copying $NAE_TRIXIE_SEED (NAE_TRIXIE_SEED)"
    cp -a "$NAE_TRIXIE_SEED" "$tmp"
  else
    log "debootstrap trixie (about 1.4 GB; 3-15 min)"
    local inc; inc=$(IFS=,; echo "${packages[*]}")
    debootstrap --variant=minbase --include="$inc" trixie "$tmp" "$mirror" >"$cache/debootstrap.log" 2>&1 ||
      die "debootstrap failed (last lines of $cache/debootstrap.log: $(tail -n3 "$cache/debootstrap.log" | tr '\n' ' '))"
  fi
  log "root made in $(took "$t0") s"
  t0=$(now)
  echo "deb $mirror trixie-backports main" >"$tmp/etc/apt/sources.list.d/backports.list"
  local opt=/opt/libcamera-0.7.1
  in_root "$tmp" sh -ec "
    apt-get update -q
    apt-get install -y -q --no-install-recommends ${packages[*]}
    apt-get install -y -q --no-install-recommends libcamera0.7/trixie-backports  # only it: -t would upgrade 0.4
    mkdir -p /tmp/gstlc $opt/gstreamer-1.0 /nae/src /nae/trixie-build /nae/out /nae/build /nae/tests
    cd /tmp/gstlc
    apt-get download -q -t trixie-backports gstreamer1.0-libcamera
    dpkg-deb -x gstreamer1.0-libcamera_*.deb x
    cp x/usr/lib/x86_64-linux-gnu/gstreamer-1.0/libgstlibcamera.so $opt/gstreamer-1.0/
    ls gstreamer1.0-libcamera_*.deb > $opt/version
    dpkg-query -W gstreamer1.0-libcamera | grep -q 0\.4\. || { echo \"gstreamer1.0-libcamera is not 0.4\"; exit 1; }
    rm -rf /tmp/gstlc
    apt-get clean" >&2 || die "installing the packages in the root failed"
  log "packages (libcamera 0.4.0 + 0.7.1) installed in $(took "$t0") s"
  mv "$tmp" "$root"
}

# The cache key: the recipe (package list and the functions that make the root).
hash=$({ echo "${packages[*]} $mirror"; declare -f in_root make_root; } | sha256sum | cut -c1-12)
root=$cache/trixie-root-$hash
exec 9>"$cache/trixie.lock"
flock 9   # one build tree at a time makes the root or builds in it
[[ -d $root ]] || make_root

# The guest kernel: Debian 13's (uvcvideo in Debian 12's 6.1 rejects the batch
# auto_exposure=manual + exposure_time_absolute that libcamera sends, see
# docs/testing.md), cached next to make-guest.sh's, downloaded in the root since
# the host's apt knows only Debian 12.  Stale package lists: update once, retry.
kernel_pkg() {
  chroot "$root" apt-cache depends linux-image-amd64 2>/dev/null |
    awk '$1 == "Depends:" && $2 ~ /^linux-image-[0-9]/ { print $2; exit }'
}
kernel_cached() { ls "$cache/${kpkg}"_*_amd64.deb >/dev/null 2>&1; }
kernel_download() {
  rm -rf "$root/tmp/kernel" && mkdir -p "$root/tmp/kernel"
  in_root "$root" sh -c "cd /tmp/kernel && apt-get download -q $kpkg" >&2 &&
    mv "$root"/tmp/kernel/*.deb "$cache/"
  local rc=$?
  rm -rf "$root/tmp/kernel"
  return $rc
}
kpkg=$(kernel_pkg)
if [[ -z $kpkg ]] || ! kernel_cached; then
  t0=$(now)
  if [[ -z $kpkg ]] || ! kernel_download; then
    log "updating the root's package lists"
    in_root "$root" apt-get update -q >&2 || true
    kpkg=$(kernel_pkg)
    if [[ -z $kpkg ]] || ! kernel_download; then
      die "cannot download Debian 13's kernel package ${kpkg:-linux-image-amd64}"
    fi
  fi
  log "downloaded $kpkg in $(took "$t0") s"
fi

[[ $build != - ]] || { echo "$root $kpkg"; exit 0; }

# The plugin, built in the root: the source read-only, the build tree in BUILD_DIR.
out=$build/tests/vm/trixie-build
mkdir -p "$out"
t0=$(now)
mount --bind -o ro "$src" "$root/nae/src"
mount --bind "$out" "$root/nae/trixie-build"
rc=0
in_root "$root" sh -ec '
  [ -f /nae/trixie-build/build.ninja ] ||
    meson setup /nae/trixie-build /nae/src -Dtests=false -Dbenchmarks=disabled -Dopencv=disabled >/nae/trixie-build/setup.log
  ninja -C /nae/trixie-build gst/libgstnoiseawareae.so >/nae/trixie-build/ninja.log' || rc=$?
umount "$root/nae/trixie-build" "$root/nae/src"
((rc == 0)) || die "building the plugin in the root failed: $(tail -n 20 "$out/ninja.log" "$out/setup.log" 2>/dev/null)"
log "plugin built in the root in $(took "$t0") s"
echo "$root $kpkg"
