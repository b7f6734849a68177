#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# The install tree and the Debian package (cmake/Install.cmake, deploy/, debian/), in three CTest
# tests. MODE tree (Package.InstallTreeAndUnit):
#  1. cmake --install into a DESTDIR staging root, with the build's own prefix (the daemon's model
#     directory is compiled in for it): the files, the config through --check-config with the
#     staged model, the LCM types (C++ compiles, Python imports, jar);
#  2. systemd-sysusers and systemd-analyze verify/security against the staged tree (--root):
#     verify must print nothing, the exposure score must be <= 4.0 and the one in docs/deploy.md.
# MODE deb (Package.DebhelperPackage):
#  3. tools/package (dpkg-buildpackage with debhelper) into BUILD_DIR/package-test: the files at
#     /usr in the package each belongs to, the dependencies, the conffile, hardening (BIND_NOW, fortify, stack protector), the
#     maintainer scripts from debhelper (sysusers, deb-systemd-helper), lintian's verdict, for
#     each of the five packages; they are left in BUILD_DIR/package-test/debs for the third test.
# MODE install (Package.DpkgInstallIntoAnOverlay, after the second):
#  4. dpkg -i of that package into a throwaway overlay of /, in a private mount namespace: verify
#     of the installed unit, the installed daemon as the lfslam user, purge. Exits 77 (skipped)
#     where root may not make a mount namespace.
# Usage: test_package.sh MODE BUILD_DIR SOURCE_DIR PREFIX BINDIR SYSCONFDIR DATADIR INCLUDEDIR
#                        DOCDIR PYTHONDIR(relative to PREFIX) CXX
set -euo pipefail
mode=$1
shift
[[ $mode == tree || $mode == deb || $mode == install ]] ||
  { echo "test_package.sh: MODE must be tree, deb or install" >&2; exit 2; }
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
compgen -G "$handover/lfslam_*.deb" >/dev/null ||
  fail "$handover: no packages (Package.DebhelperPackage makes them)"
# The package's paths, whatever the test build's prefix.
bindir=/usr/bin sysconfdir=/etc datadir=/usr/share unitdir=/lib/systemd/system
mkdir -p "$tmp/debs"
cp "$handover"/*.deb "$tmp/debs/"
cat >"$tmp/in-root.sh" <<EOF
set -eu
dpkg -i /tmp/debs/*.deb >/tmp/dpkg.log 2>&1 || { cat /tmp/dpkg.log; exit 1; }
id lfslam
out=\$(systemd-analyze verify lfslamd.service 2>&1)
[ -z "\$out" ] || { echo "\$out"; echo "verify of the installed unit printed something"; exit 1; }
# What the unit's ExecStartPre and CacheDirectory= give the daemon, then a short foreground run.
$bindir/lfslamd --check-config $sysconfdir/lfslam/lfslamd.yaml
$bindir/lfslamd --version | grep -qE "^lfslamd [0-9]+\\.[0-9]+\\.[0-9]+ \\(git " ||
  { echo "the installed lfslamd --version said: \$($bindir/lfslamd --version)"; exit 1; }
# Every installed page through man itself: formatted, without a word on stderr.
pages=0
for page in /usr/share/man/man1/lfslam-*.1.gz /usr/share/man/man8/lfslamd.8.gz; do
  MANWIDTH=80 man -l "\$page" >/tmp/man.out 2>/tmp/man.err || { cat /tmp/man.err; echo "man -l \$page"; exit 1; }
  [ ! -s /tmp/man.err ] || { cat /tmp/man.err; echo "man -l \$page printed warnings"; exit 1; }
  grep -q 'EXIT STATUS' /tmp/man.out || { echo "\$page: no EXIT STATUS"; exit 1; }
  pages=\$((pages + 1))
done
[ "\$pages" -eq 5 ] || { echo "\$pages man pages installed, not 5"; exit 1; }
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
/usr/bin/python3 -c "import lfslam_lcmtypes.lfslam.health_t, lfslam_lcmtypes.bot_core.image_t"  # Debian's, not a PATH python
# The installed report tool finds its lcmlog.py, the types and matplotlib: a non-log is named.
printf 'not an LCM log%.0s\\n' 1 2 3 >/tmp/not.lcmlog
out=\$($bindir/lfslam-report /tmp/not.lcmlog --out /tmp/r.png 2>&1) && exit 1
echo "\$out" | grep -q "not.lcmlog: bad sync word .* at byte 0" || { echo "the installed lfslam-report said: \$out"; exit 1; }
systemctl enable lfslamd.service 2>/dev/null  # the robot's command, offline here
[ -L /etc/systemd/system/multi-user.target.wants/lfslamd.service ] || { echo "enable"; exit 1; }
dpkg --purge lfslam lfslam-tools python3-lfslam-lcmtypes liblfslam-lcmtypes-java \
  liblfslam-lcmtypes-dev >/tmp/dpkg.log 2>&1 || { cat /tmp/dpkg.log; exit 1; }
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
  cp -r "$2/debs" "$2/in-root.sh" "$o/root/tmp/"
  chroot "$o/root" sh /tmp/in-root.sh' _ "$tmp/ovl" "$tmp" ||
  fail "the package installed into an overlay of /"
echo "dpkg -i: installed, verify silent, 5 man pages, lfslamd ran as lfslam on the installed" \
     "model, enabled, purged"
echo "test_package install: passed in $((SECONDS - start)) s"
exit 0
}

deb_part() {
# --- 3. the robot's packages, as tools/package makes them -----------------------------------------
out=$("$src/tools/package" "$build/package-test" 2>&1) || { echo "$out"; fail "tools/package"; }
mapfile -t debs < <(grep '\.deb$' <<<"$out")
version=$(sed -n '1s/^lfslam (\([^)]*\)).*/\1/p' "$src/debian/changelog")
((${#debs[@]} == 5)) || { echo "$out"; fail "tools/package made ${#debs[@]} packages, not 5"; }
echo "tools/package: ${debs[*]##*/} in $((SECONDS - start)) s"
# What each package must hold (the rest of the install is split among them: dh_missing fails the
# build on a file no package takes).
declare -A want=(
  [lfslam]="/usr/bin/lfslamd /usr/bin/lfslam-refocus /usr/bin/lfslam-cameras
    /lib/systemd/system/lfslamd.service /usr/lib/sysusers.d/lfslam.conf
    /lib/udev/rules.d/70-lfslam.rules /etc/lfslam/lfslamd.yaml
    /usr/share/lfslam/models/selfie_segmentation_landscape.onnx
    /usr/share/lfslam/models/selfie_segmentation.onnx /usr/share/lfslam/models/LICENSE
    /usr/share/lfslam/models/NOTICE /usr/share/doc/lfslam/copyright
    /usr/share/doc/lfslam/changelog.gz /usr/share/doc/lfslam/deploy.md.gz
    /usr/share/man/man8/lfslamd.8.gz /usr/share/man/man1/lfslam-cameras.1.gz"
  [lfslam-tools]="/usr/bin/lfslam-report /usr/bin/lfslam-spy /usr/share/java/lfslam-spy.jar
    /usr/share/lfslam/python/lcmlog.py /usr/share/doc/lfslam-tools/spy.md.gz
    /usr/share/man/man1/lfslam-spy.1.gz /usr/share/man/man1/lfslam-report.1.gz"
  [liblfslam-lcmtypes-dev]="/usr/share/pkgconfig/lfslam-lcmtypes.pc
    /usr/include/lfslam-lcmtypes/bot_core/image_t.hpp"
  [liblfslam-lcmtypes-java]="/usr/share/java/lfslam-lcmtypes.jar
    /usr/share/java/lfslam-lcmtypes-$version.jar"
  [python3-lfslam-lcmtypes]="/usr/lib/python3/dist-packages/lfslam_lcmtypes/bot_core/image_t.py
    /usr/lib/python3/dist-packages/lfslam_lcmtypes/lfslam/health_t.py")
for deb in "${debs[@]}"; do
  name=$(dpkg-deb -f "$deb" Package)
  [[ -n ${want[$name]:-} ]] || fail "an unexpected package: $name"
  dpkg-deb -c "$deb" | awk '$1 !~ /^d/ { sub(/^\./, "", $6); print $6 }' | sort >"$tmp/$name.txt"
  for f in ${want[$name]}; do grep -qx "$f" "$tmp/$name.txt" || fail "not in $name: $f"; done
  grep '^/lib/sysusers.d/\|^/usr/local/\|/dist-packages/\(bot_core\|lfslam\)/' "$tmp/$name.txt" &&
    fail "$name: a second sysusers file, /usr/local, or a top-level bot_core/lfslam module"
  [[ $name == lfslam ]] && deb_daemon=$deb
  [[ $name == lfslam-tools ]] && deb_tools=$deb
done
python3 "$src/test/system/package/check_file_table.py" "$src/docs/deploy.md" "$tmp" ||
  fail "docs/deploy.md's file table and the packages differ (above)"
depends=$(dpkg-deb -f "$deb_daemon" Depends)
for d in pocl-opencl-icd liblcm1 libopencv-dnn406 libsystemd0 libyaml-cpp0.7 systemd; do
  grep -qE "(^|[ ,|])$d( |,|$)" <<<"$depends" || fail "lfslam does not depend on $d: $depends"
done
depends=$(dpkg-deb -f "$deb_tools" Depends)
for d in python3 python3-matplotlib python3-lfslam-lcmtypes liblcm-java libjchart2d-java \
         liblfslam-lcmtypes-java; do
  grep -qE "(^|[ ,|])$d( |,|$)" <<<"$depends" || fail "lfslam-tools does not depend on $d: $depends"
done
mkdir -p "$tmp/ctrl" "$tmp/data"
dpkg-deb -e "$deb_daemon" "$tmp/ctrl"
dpkg-deb -x "$deb_daemon" "$tmp/data"
grep -qx /etc/lfslam/lfslamd.yaml "$tmp/ctrl/conffiles" || fail "the config is not a conffile"
# debhelper's snippets: the user before anything else, the unit through deb-systemd-helper
# (recorded, not enabled), no systemctl of our own.
grep -q 'systemd-sysusers' "$tmp/ctrl/postinst" || fail "postinst makes no user"
grep -q "deb-systemd-helper update-state 'lfslamd.service'" "$tmp/ctrl/postinst" ||
  fail "postinst does not record the unit with deb-systemd-helper"
# --no-enable's snippet: links only for a unit that was installed and enabled before.
grep -q "deb-systemd-helper debian-installed 'lfslamd.service'" "$tmp/ctrl/postinst" ||
  fail "postinst enables the service on a first install"
grep -q "deb-systemd-helper purge 'lfslamd.service'" "$tmp/ctrl/postrm" || fail "postrm purge"
# Hardening (dpkg-buildflags hardening=+all): PIE, the stack protector, fortified calls, RELRO and
# -z now, as devscripts' hardening-check sees them. Control-flow protection (-fcf-protection) is
# not part of bookworm's +all and not asked for.
hardening-check --nocfprotection "$tmp"/data/usr/bin/lfslam{d,-refocus,-cameras} ||
  fail "hardening-check (above)"
# lintian --pedantic: no error, and no warning but the one docs/deploy.md justifies.
lintian --pedantic --tag-display-limit 0 "${debs[@]}" >"$tmp/lintian.txt" 2>&1 || true
cat "$tmp/lintian.txt"
grep -E '^[EW]: ' "$tmp/lintian.txt" | grep -v 'appstream-metadata-missing-modalias-provide' &&
  fail "lintian errors or warnings (above)"
grep -qF 'appstream-metadata-missing-modalias-provide' "$src/docs/deploy.md" ||
  fail "docs/deploy.md does not justify lintian's remaining warning"
rm -rf "$handover"
mkdir -p "$handover"
cp "${debs[@]}" "$handover/"
echo "packages: $(du -ck "${debs[@]}" | tail -1 | cut -f1) KiB in all; lfslam: $(wc -l <"$tmp/lfslam.txt") files"
echo "test_package deb: passed in $((SECONDS - start)) s"
exit 0
}

for tool in systemd-analyze systemd-sysusers dpkg-deb dpkg-buildpackage dh lintian hardening-check; do
  command -v $tool >/dev/null ||
    fail "$tool not found (tools/setup installs systemd, dpkg-dev, debhelper, lintian, devscripts)"
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
stage=$tmp/stage
handover=$build/package-test/debs
[[ $mode == install ]] && install_part
[[ $mode == deb ]] && deb_part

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
  "$datadir/java/lfslam-spy.jar" "$bindir/lfslam-report" "$datadir/lfslam/python/lcmlog.py"
  "$unitdir/lfslamd.service" "$prefix/lib/sysusers.d/lfslam.conf"
  "$prefix/lib/udev/rules.d/70-lfslam.rules" "$sysconfdir/lfslam/lfslamd.yaml"
  "$datadir/lfslam/models/selfie_segmentation.onnx"
  "$datadir/lfslam/models/selfie_segmentation_landscape.onnx"
  "$datadir/java/lfslam-lcmtypes.jar" "$datadir/pkgconfig/lfslam-lcmtypes.pc"
  "$pythondir/lfslam_lcmtypes/lfslam/__init__.py" "$pythondir/lfslam_lcmtypes/bot_core/__init__.py" "$docdir/deploy.md"
  "$docdir/copyright" "$datadir/lfslam/models/LICENSE" "$datadir/lfslam/models/NOTICE"
  "$datadir/man/man8/lfslamd.8.gz" "$datadir/man/man1/lfslam-cameras.1.gz"
  "$datadir/man/man1/lfslam-refocus.1.gz" "$datadir/man/man1/lfslam-spy.1.gz"
  "$datadir/man/man1/lfslam-report.1.gz")
for t in "${types[@]}"; do
  expected+=("$includedir/lfslam-lcmtypes/$t.hpp" "$pythondir/lfslam_lcmtypes/$t.py")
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
    cls = getattr(importlib.import_module("lfslam_lcmtypes." + pkg + "." + name), name)
    assert len(cls._get_packed_fingerprint()) == 8, t
EOF
python3 - "$stage$datadir/java/lfslam-lcmtypes.jar" "${types[@]}" <<'EOF' || fail "the jar"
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

echo "test_package tree: passed in $((SECONDS - start)) s"
