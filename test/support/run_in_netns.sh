#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Runs a command inside a private network namespace whose only interface is lo (no test
# may send to another host): lo up, 127.0.0.2..6 added for Aravis' GV fake cameras, a multicast route for LCM.
# Nothing it starts can reach another host. Exits 77 (CTest: skipped) when no namespace can be
# made (no unshare or ip, or not permitted) or arv-fake-gv-camera-0.8 is missing.
# Usage: test/support/run_in_netns.sh COMMAND [ARGS...]
set -u
# Listing a GoogleTest program's cases (gtest_discover_tests) needs no network.
if [[ "${2:-}" == --gtest_list_tests ]]; then exec "$@"; fi
if ! command -v arv-fake-gv-camera-0.8 >/dev/null; then
  echo "SKIP: arv-fake-gv-camera-0.8 is not installed (Debian: aravis-tools)"
  exit 77
fi
if ! command -v unshare >/dev/null || ! command -v ip >/dev/null; then
  echo "SKIP: unshare (util-linux) or ip (iproute2) is missing"
  exit 77
fi
# Root: a network namespace; otherwise inside a user namespace that maps us to root.
flags=-n
[[ $(id -u) -eq 0 ]] || flags=-rn
if ! unshare "$flags" true 2>/dev/null; then
  echo "SKIP: unshare $flags is not permitted here"
  exit 77
fi
exec unshare "$flags" bash -c '
  set -e
  ip link set lo up
  for i in 2 3 4 5 6; do ip addr add 127.0.0.$i/8 dev lo; done
  ip route add 224.0.0.0/4 dev lo
  exec "$@"' run_in_netns "$@"
