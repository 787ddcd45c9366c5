#!/usr/bin/env bash
# Builds the Debian packages of one architecture from a CMake build of this tree (issue 18):
#   facemorphd_VERSION_ARCH.deb        the daemon, units, udev rules, sysusers/tmpfiles, conffile
#   facemorph-tools_VERSION_ARCH.deb   facemorph, facemorphctl
#   facemorph-models_VERSION_all.deb   the two models in /usr/share/facemorph
# Usage: packaging/build-deb.sh ARCH OUT_DIR      (ARCH amd64 or arm64; `make package` runs it)
#
# No debhelper: the three programs are built in build/pkg-ARCH (the cross build of arm64 with
# the project's own toolchain file, as `make cross-build` does it), installed with
# `cmake --install` into a staging tree, split into the packages, and assembled with dpkg-dev's
# own tools: dpkg-shlibdeps computes the Depends of the target architecture's libraries (the
# arm64 ones from the multiarch directories `make cross-deps` fills), dpkg-gencontrol writes the
# control files from packaging/debian/control and changelog, dpkg-deb builds (root:root owned,
# no fakeroot). The compiler flags are Debian's (dpkg-buildflags, hardening=+all) on top of the
# project's Release build.
set -euo pipefail
arch=${1:-} out=${2:-}
if [ -z "$arch" ] || [ -z "$out" ]; then echo "usage: build-deb.sh amd64|arm64 OUT_DIR" >&2; exit 2; fi
src=$(cd "$(dirname "$0")/.." && pwd)
host_arch=$(dpkg --print-architecture)
build=$src/build/pkg-$arch
work=$src/build/pkg-work-$arch
jobs=${JOBS:-2}

cmake_args=()
case $arch in
  "$host_arch") strip=strip; cc=gcc ;;
  arm64)
    # Debian's arm64 baseline (armv8-a), not the board's -mcpu: the package runs on any arm64.
    cmake_args+=(-DCMAKE_TOOLCHAIN_FILE="$src/toolchain/aarch64-linux-gnu.cmake" -DFM_BOARD_CPU=)
    strip=aarch64-linux-gnu-strip; cc=aarch64-linux-gnu-gcc ;;
  *) echo "build-deb: architecture '$arch' is not supported (amd64 or arm64)" >&2; exit 2 ;;
esac
command -v "$strip" >/dev/null || { echo "build-deb: $strip is missing (make cross-deps)" >&2; exit 1; }
# dpkg-architecture sets DEB_HOST_* for the tools below (dpkg-buildflags, -shlibdeps, -gencontrol).
in_arch() { CC=$cc dpkg-architecture -a"$arch" -c "$@"; }

echo "== $arch: configure and build (facemorphd facemorph facemorphctl) in $build"
flags=$(cd "$src" && DEB_BUILD_MAINT_OPTIONS=hardening=+all DEB_CFLAGS_MAINT_STRIP="-g -O2" \
        DEB_CXXFLAGS_MAINT_STRIP="-g -O2" in_arch dpkg-buildflags --export=sh)
eval "$flags"
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
  -DFM_BUILD_TESTS=OFF -DFM_BUILD_BENCHMARKS=OFF "${cmake_args[@]}" \
  "-DCMAKE_C_FLAGS=$CPPFLAGS $CFLAGS" "-DCMAKE_CXX_FLAGS=$CPPFLAGS $CXXFLAGS" \
  "-DCMAKE_EXE_LINKER_FLAGS=$LDFLAGS" >/dev/null
nice cmake --build "$build" -j"$jobs" --target facemorphd facemorph facemorphctl

echo "== $arch: stage and split"
rm -rf "$work"
mkdir -p "$work/debian" "$out"
cp "$src"/packaging/debian/{control,changelog} "$work/debian/"
stage=$work/stage
DESTDIR=$stage cmake --install "$build" >/dev/null
version=$(dpkg-parsechangelog -l "$src/packaging/debian/changelog" -SVersion)
# File times and the archives' own clamped to the changelog's date (reproducible packages).
SOURCE_DATE_EPOCH=$(dpkg-parsechangelog -l "$src/packaging/debian/changelog" -STimestamp)
export SOURCE_DATE_EPOCH

# take PKG PATH...: moves the staged PATHs into package PKG's tree.
take() {
  local pkg=$1 p; shift
  for p in "$@"; do
    [ -e "$stage/$p" ] || { echo "build-deb: $p was not installed by cmake --install" >&2; exit 1; }
    mkdir -p "$work/debian/$pkg/$(dirname "$p")"
    mv "$stage/$p" "$work/debian/$pkg/$p"
  done
}
unitdir=lib/systemd/system
[ -d "$stage/$unitdir" ] || unitdir=usr/lib/systemd/system
take facemorphd usr/sbin/facemorphd "$unitdir/facemorphd.service" "$unitdir/facemorphd.socket" \
  lib/udev/rules.d/60-facemorph.rules usr/lib/sysusers.d/facemorph.conf usr/lib/tmpfiles.d/facemorph.conf \
  etc/facemorph/facemorphd.conf usr/share/man/man8/facemorphd.8 usr/share/man/man5/facemorphd.conf.5
take facemorph-tools usr/bin/facemorph usr/bin/facemorphctl usr/share/man/man1/facemorph.1 usr/share/man/man1/facemorphctl.1
take facemorph-models usr/share/facemorph/face_model.fmssm usr/share/facemorph/head_model.fmhm
left=$(find "$stage" -type f -o -type l)
[ -z "$left" ] || { echo "build-deb: installed but in no package: $left" >&2; exit 1; }

for pkg in facemorphd facemorph-tools facemorph-models; do
  root=$work/debian/$pkg
  doc=$root/usr/share/doc/$pkg
  mkdir -p "$doc" "$root/DEBIAN"
  cp "$src/packaging/debian/copyright" "$doc/copyright"
  gzip -9n -c "$src/packaging/debian/changelog" > "$doc/changelog.gz"
  [ ! -d "$root/usr/share/man" ] || find "$root/usr/share/man" -type f -exec gzip -9n {} +
  if [ -f "$src/packaging/debian/$pkg.lintian-overrides" ]; then
    install -D -m 0644 "$src/packaging/debian/$pkg.lintian-overrides" "$root/usr/share/lintian/overrides/$pkg"
  fi
  find "$root" -type d -exec chmod 0755 {} +
  find "$root" -type f -exec chmod 0644 {} +
  elves=()
  for b in "$root"/usr/bin/* "$root"/usr/sbin/*; do
    [ -f "$b" ] || continue
    "$strip" --remove-section=.comment --remove-section=.note --strip-unneeded "$b"
    chmod 0755 "$b"; elves+=("$b")
  done
  for s in postinst prerm postrm; do
    [ ! -f "$src/packaging/debian/$pkg.$s" ] || install -m 0755 "$src/packaging/debian/$pkg.$s" "$root/DEBIAN/$s"
  done
  if [ -d "$root/etc" ]; then (cd "$root" && find etc -type f -printf '/%p\n' | sort) > "$root/DEBIAN/conffiles"; fi
  (cd "$root" && find . -path ./DEBIAN -prune -o -type f -printf '%P\0' | LC_ALL=C sort -z | xargs -0 md5sum) > "$root/DEBIAN/md5sums"
  subst=$work/debian/$pkg.substvars
  echo "misc:Depends=" > "$subst"
  if [ ${#elves[@]} -gt 0 ]; then (cd "$work" && in_arch dpkg-shlibdeps -T"$subst" "${elves[@]/#$work\//-e}"); fi
  (cd "$work" && in_arch dpkg-gencontrol -p"$pkg" -T"$subst" -P"$root")
  dpkg-deb --root-owner-group -Zxz --build "$root" "$out/" >/dev/null
done
pkg_arch() { [ "$1" = facemorph-models ] && echo all || echo "$arch"; }
for pkg in facemorphd facemorph-tools facemorph-models; do
  f=$out/${pkg}_${version}_$(pkg_arch $pkg).deb
  echo "   $(stat -c %s "$f") bytes  $f"
done
