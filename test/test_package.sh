#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# The install tree and the Debian package of this build (cmake/Install.cmake, deploy/), in two
# CTest tests. MODE tree (Package.InstallTreeUnitAndDebianPackage):
#  1. cmake --install into a DESTDIR staging root, with the build's own prefix (the daemon's model
#     directory is compiled in for it, part 4 checks it): the files, the config through
#     --check-config with the staged model, the LCM types (C++ compiles, Python imports, jar);
#  2. systemd-sysusers and systemd-analyze verify/security against the staged tree (--root):
#     verify must print nothing, the exposure score must be <= 4.0 and the one in docs/deploy.md;
#  3. cpack -G DEB: the package holds the same files, its dependencies and conffile; it is left
#     in BUILD_DIR/package-test/lfslam.deb for the second test.
# MODE install (Package.DpkgInstallIntoAnOverlay, after the first):
#  4. dpkg -i of that package into a throwaway overlay of /, in a private mount namespace: verify
#     of the installed unit, the installed daemon as the lfslam user, purge. Exits 77 (skipped)
#     where root may not make a mount namespace.
# Usage: test_package.sh MODE BUILD_DIR SOURCE_DIR PREFIX BINDIR SYSCONFDIR DATADIR INCLUDEDIR
#                        DOCDIR PYTHONDIR(relative to PREFIX) CXX
set -euo pipefail
mode=$1
shift
[[ $mode == tree || $mode == install ]] || { echo "test_package.sh: MODE must be tree or install" >&2; exit 2; }
build=$1 src=$2 prefix=$3 bindir=$4 sysconfdir=$5 datadir=$6 includedir=$7 docdir=$8
pythondir=$prefix/$9 cxx=${10}
unitdir=$prefix/lib/systemd/system
start=$SECONDS

fail() { echo "FAIL: $*" >&2; exit 1; }

install_part() {
# --- 4. installed for real, into a throwaway overlay of / ---------------------------------------
if [[ $(id -u) -ne 0 ]] || ! unshare -m true 2>/dev/null; then
  echo "SKIP: dpkg -i into an overlay needs root and a private mount namespace"
  exit 77
fi
[[ -f $handover ]] || fail "$handover: missing (Package.InstallTreeUnitAndDebianPackage makes it)"
cp "$handover" "$tmp/lfslam.deb"
cat >"$tmp/in-root.sh" <<EOF
set -eu
dpkg -i /tmp/lfslam.deb >/tmp/dpkg.log 2>&1 || { cat /tmp/dpkg.log; exit 1; }
id lfslam
out=\$(systemd-analyze verify lfslamd.service 2>&1)
[ -z "\$out" ] || { echo "\$out"; echo "verify of the installed unit printed something"; exit 1; }
# What the unit's ExecStartPre and CacheDirectory= give the daemon, then a short foreground run.
$bindir/lfslamd --check-config $sysconfdir/lfslam/lfslamd.yaml
$bindir/lfslamd --version | grep -qE "^lfslamd [0-9]+\\.[0-9]+\\.[0-9]+ \\(git " ||
  { echo "the installed lfslamd --version said: \$($bindir/lfslamd --version)"; exit 1; }
mkdir -p /var/cache/lfslam && chown lfslam:lfslam /var/cache/lfslam
# PATH as systemd sets it: PoCL runs ld to link its kernels. First in, first out: all 3 processed.
cd / && setpriv --reuid=lfslam --regid=lfslam --init-groups env -i HOME=/nonexistent \
  PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin POCL_CACHE_DIR=/var/cache/lfslam/pocl \
  $bindir/lfslamd --config $sysconfdir/lfslam/lfslamd.yaml --set lcm.url=memq:// \
  --set pipeline.overflow=drop_oldest \
  --max-snapshots 3 >/tmp/run.log 2>&1 || { cat /tmp/run.log; exit 1; }
model=$datadir/lfslam/models/selfie_segmentation_landscape.onnx
grep -qF "segmentation fused (dnn (\$model))" /tmp/run.log ||
  { cat /tmp/run.log; echo "the installed daemon did not use the installed model"; exit 1; }
grep -qE "processed +3" /tmp/run.log || { cat /tmp/run.log; exit 1; }
/usr/bin/python3 -c "import lfslam.health_t, bot_core.image_t"  # Debian's, not a PATH python
# The installed report tool finds its lcmlog.py, the types and matplotlib: a non-log is named.
printf 'not an LCM log%.0s\\n' 1 2 3 >/tmp/not.lcmlog
out=\$($bindir/lfslam-report /tmp/not.lcmlog --out /tmp/r.png 2>&1) && exit 1
echo "\$out" | grep -q "not.lcmlog: bad sync word .* at byte 0" || { echo "the installed lfslam-report said: \$out"; exit 1; }
systemctl enable lfslamd.service 2>/dev/null  # the robot's command, offline here
[ -L /etc/systemd/system/multi-user.target.wants/lfslamd.service ] || { echo "enable"; exit 1; }
dpkg --purge lfslam >/tmp/dpkg.log 2>&1 || { cat /tmp/dpkg.log; exit 1; }
for f in $bindir/lfslamd $unitdir/lfslamd.service $sysconfdir/lfslam /var/cache/lfslam \
         /etc/systemd/system/multi-user.target.wants/lfslamd.service; do
  [ ! -e \$f ] && [ ! -L \$f ] || { echo "purge left \$f behind"; exit 1; }
done
EOF
# Private mounts (unshare's default): the overlay and the binds vanish with the namespace.
unshare -m bash -c '
  set -e
  mount --make-rprivate /
  o=$1
  mkdir -p "$o"
  mount -t tmpfs tmpfs "$o"
  mkdir -p "$o/up" "$o/work" "$o/root"
  mount -t overlay overlay -o "lowerdir=/,upperdir=$o/up,workdir=$o/work" "$o/root"
  for m in proc sys dev; do mount --rbind "/$m" "$o/root/$m"; done
  cp "$2/lfslam.deb" "$2/in-root.sh" "$o/root/tmp/"
  chroot "$o/root" sh /tmp/in-root.sh' _ "$tmp/ovl" "$tmp" ||
  fail "the package installed into an overlay of /"
echo "dpkg -i: installed, verify silent, lfslamd ran as lfslam on the installed model," \
     "enabled, purged"
echo "test_package install: passed in $((SECONDS - start)) s"
exit 0
}

for tool in systemd-analyze systemd-sysusers cpack dpkg-deb; do
  command -v $tool >/dev/null || fail "$tool not found (tools/setup installs systemd and dpkg-dev)"
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
stage=$tmp/stage
handover=$build/package-test/lfslam.deb
[[ $mode == install ]] && install_part

# --- 1. the staged install ---------------------------------------------------------------
DESTDIR=$stage cmake --install "$build" >"$tmp/install.log" 2>&1 ||
  { cat "$tmp/install.log"; fail "cmake --install"; }

# Every LCM type, from the .lcm files: bot_core_image_t.lcm -> bot_core/image_t.
types=()
shopt -s nullglob
for f in "$src"/lcmtypes/*.lcm; do
  stem=$(basename "$f" .lcm)
  pkg=${stem%%_*}; [[ $stem == bot_core_* ]] && pkg=bot_core
  types+=("$pkg/${stem#"${pkg}"_}")
done
((${#types[@]} > 0)) || fail "no LCM types in $src/lcmtypes"

expected=(
  "$bindir/lfslamd" "$bindir/lfslam-refocus" "$bindir/lfslam-cameras" "$bindir/lfslam-spy"
  "$datadir/java/lfslam_spy.jar" "$bindir/lfslam-report" "$datadir/lfslam/python/lcmlog.py"
  "$unitdir/lfslamd.service" "$prefix/lib/sysusers.d/lfslam.conf"
  "$prefix/lib/udev/rules.d/70-lfslam.rules" "$sysconfdir/lfslam/lfslamd.yaml"
  "$datadir/lfslam/models/selfie_segmentation.onnx"
  "$datadir/lfslam/models/selfie_segmentation_landscape.onnx"
  "$datadir/java/lfslam_lcmtypes.jar" "$datadir/pkgconfig/lfslam-lcmtypes.pc"
  "$pythondir/lfslam/__init__.py" "$pythondir/bot_core/__init__.py" "$docdir/deploy.md"
  "$docdir/copyright" "$datadir/lfslam/models/LICENSE" "$datadir/lfslam/models/NOTICE"
  "$datadir/man/man8/lfslamd.8.gz" "$datadir/man/man1/lfslam-cameras.1.gz"
  "$datadir/man/man1/lfslam-refocus.1.gz" "$datadir/man/man1/lfslam-spy.1.gz"
  "$datadir/man/man1/lfslam-report.1.gz")
for t in "${types[@]}"; do
  expected+=("$includedir/lfslam-lcmtypes/$t.hpp" "$pythondir/$t.py")
done
# The installed files, before sysusers and verify add some (part 3 compares the package).
(cd "$stage" && find . -type f | sed 's|^\.||' | sort) >"$tmp/stage.txt"
for f in "${expected[@]}"; do [[ -f $stage$f ]] || fail "not installed: $f"; done
for f in "$bindir/lfslamd" "$bindir/lfslam-refocus" "$bindir/lfslam-cameras" "$bindir/lfslam-spy"; do
  [[ -x $stage$f ]] || fail "not executable: $f"
done
echo "install: ${#expected[@]} expected files present ($(find "$stage" -type f | wc -l) in all)"

# The installed config, with the installed model (the binary would look outside the stage).
"$stage$bindir/lfslamd" --check-config "$stage$sysconfdir/lfslam/lfslamd.yaml" \
  --set segmentation.dnn.model="$stage$datadir/lfslam/models/selfie_segmentation_landscape.onnx" ||
  fail "the installed config does not pass --check-config"
grep -qE '^ *kind: *fused' "$stage$sysconfdir/lfslam/lfslamd.yaml" ||
  fail "the robot's config does not use the fused segmenter"

# LCM types: the C++ headers compile through the installed pkg-config file, Python imports,
# the jar has every class.
{ for t in "${types[@]}"; do echo "#include <$t.hpp>"; done; echo "int main() {}"; } >"$tmp/lcm.cpp"
cflags=$(PKG_CONFIG_PATH=$stage$datadir/pkgconfig PKG_CONFIG_SYSROOT_DIR=$stage \
         pkg-config --cflags lfslam-lcmtypes) || fail "pkg-config lfslam-lcmtypes"
"$cxx" -std=c++20 -fsyntax-only $cflags "$tmp/lcm.cpp" ||
  fail "the installed C++ headers do not compile"
PYTHONPATH=$stage$pythondir python3 - "${types[@]}" <<'EOF' || fail "the installed Python types"
import importlib, sys
for t in sys.argv[1:]:
    pkg, name = t.split("/")
    cls = getattr(importlib.import_module(pkg + "." + name), name)
    assert len(cls._get_packed_fingerprint()) == 8, t
EOF
python3 - "$stage$datadir/java/lfslam_lcmtypes.jar" "${types[@]}" <<'EOF' || fail "the jar"
import sys, zipfile
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
missing = [t for t in sys.argv[2:] if t + ".class" not in names]
assert not missing, "missing classes: %s" % missing
EOF

# --- 2. user, unit verify and security, against the staged tree -----------------------------
mkdir -p "$stage/etc"  # sysusers writes passwd and group there (a /usr/local tree has no etc/)
systemd-sysusers --root="$stage" >"$tmp/sysusers.log" 2>&1 ||
  { cat "$tmp/sysusers.log"; fail "systemd-sysusers --root on the staged tree"; }
grep -qE '^lfslam:x:[0-9]+:[0-9]+:.*:/usr/sbin/nologin$' "$stage/etc/passwd" ||
  fail "sysusers made no lfslam system user"
unit=$stage$unitdir/lfslamd.service
groups=$(sed -n 's/^SupplementaryGroups=//p' "$unit")
rules=$stage$prefix/lib/udev/rules.d/70-lfslam.rules
groups+=" $(grep -o 'GROUP="[^"]*"' "$rules" | cut -d'"' -f2)"
for g in $groups; do
  grep -qE "^$g:x:[0-9]+:(.*,)?lfslam(,|$)" "$stage/etc/group" ||
    fail "group $g (unit or udev rules) is not made by sysusers with lfslam in it"
done
grep -qx "User=lfslam" "$unit" || fail "the unit does not run as lfslam"
grep -qx "ExecStartPre=$bindir/lfslamd --check-config $sysconfdir/lfslam/lfslamd.yaml" "$unit" ||
  fail "the unit does not check its config in ExecStartPre"

# verify needs the units the service depends on (sysinit.target, ...): the host's, beside ours.
mkdir -p "$stage/usr/lib/systemd/system"
cp -rn /usr/lib/systemd/system/. "$stage/usr/lib/systemd/system/"
out=$(cd "$tmp" && systemd-analyze verify --root="$stage" lfslamd.service 2>&1) ||
  { echo "$out"; fail "systemd-analyze verify failed"; }
[[ -z $out ]] || { echo "$out"; fail "systemd-analyze verify printed something (warnings)"; }
echo "systemd-analyze verify: silent"
security=$(cd "$tmp" &&
           systemd-analyze security --offline=yes --root="$stage" lfslamd.service 2>&1) ||
  { echo "$security"; fail "systemd-analyze security"; }
echo "exposed:"
grep '✗' <<<"$security" | sed -E 's/^✗ ([^ ]+) .* ([0-9.]+)$/  \1 \2/'
score_line=$(grep 'Overall exposure level' <<<"$security") || fail "no exposure level"
echo "$score_line"
score=$(sed -E 's/.*lfslamd.service: ([0-9.]+).*/\1/' <<<"$score_line")
awk -v s="$score" 'BEGIN { exit !(s <= 4.0) }' || fail "exposure $score is above 4.0"
grep -qF "lfslamd.service: $score" "$src/docs/deploy.md" ||
  fail "docs/deploy.md does not give the measured exposure $score"

# --- 3. the Debian package ---------------------------------------------------------------
cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/cpack" >"$tmp/cpack.log" 2>&1 ||
  { cat "$tmp/cpack.log"; fail "cpack -G DEB"; }
deb=$(ls "$tmp"/cpack/lfslam_*.deb)
dpkg-deb -c "$deb" | awk '$1 !~ /^d/ { sub(/^\./, "", $6); print $6 }' | sort >"$tmp/deb.txt"
diff "$tmp/stage.txt" "$tmp/deb.txt" || fail "the package and the install tree differ (above)"
depends=$(dpkg-deb -f "$deb" Depends)
for d in pocl-opencl-icd liblcm1 libopencv-dnn406 libsystemd0 libyaml-cpp0.7 systemd; do
  grep -qE "(^|[ ,|])$d( |,|$)" <<<"$depends" || fail "the package does not depend on $d: $depends"
done
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx "$sysconfdir/lfslam/lfslamd.yaml" ||
  fail "the config is not a conffile"
for s in postinst prerm postrm; do
  dpkg-deb --ctrl-tarfile "$deb" | tar -tv "./$s" | grep -q '^-rwxr-xr-x' || fail "no executable $s"
done
echo "package: $(basename "$deb"), $(du -k "$deb" | cut -f1) KiB, $(wc -l <"$tmp/deb.txt") files"
mkdir -p "$(dirname "$handover")"
cp "$deb" "$handover"
echo "test_package tree: passed in $((SECONDS - start)) s"
