#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# The man pages (cmake/ManPages.cmake): one per installed program, in its section, made from the
# program's own --help (its first usage line is in the page), with NAME, DESCRIPTION and EXIT
# STATUS, and the sections lfslamd(8) needs on a robot (SIGNALS, ENVIRONMENT, FILES); groff
# formats each without a warning.
# Usage: test_man_pages.sh MAN_DIR LFSLAMD LFSLAM_CAMERAS SOURCE_DIR
set -euo pipefail
man_dir=$1 lfslamd=$2 cameras=$3 src=$4
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v groff >/dev/null || { echo "groff not found: skipped"; exit 77; }

declare -A first_line=(
  [lfslamd.8]="$("$lfslamd" --help | head -1)"
  [lfslam-cameras.1]="$("$cameras" --help | head -1)"
  [lfslam-report.1]="$("$src/tools/lfslam-report" --help | head -1)"
  [lfslam-spy.1]="$("$src/tools/lfslam-spy" --help | head -1)"
)
[[ -f $man_dir/lfslam-refocus.1.gz ]] && first_line[lfslam-refocus.1]=""
for page in "${!first_line[@]}"; do
  file=$man_dir/$page.gz
  [[ -f $file ]] || fail "no man page $page"
  roff=$(gzip -dc "$file")
  for section in NAME DESCRIPTION '"EXIT STATUS"' '"SEE ALSO"'; do
    grep -q "^\.SH $section" <<<"$roff" || fail "$page has no $section section"
  done
  # The usage line, as groff sets it (help2man escapes dashes): compare the words.
  words=$(head -c 40 <<<"${first_line[$page]}" | tr -cs 'A-Za-z0-9' ' ')
  text=$(groff -man -Tutf8 -P-cbou <<<"$roff" 2>/dev/null | tr -cs 'A-Za-z0-9' ' ')
  [[ $text == *"$words"* ]] || fail "$page does not hold its --help text ($words)"
  warnings=$(groff -man -Tutf8 -ww -z <<<"$roff" 2>&1)
  [[ -z $warnings ]] || fail "$page: groff warns: $warnings"
done
roff=$(gzip -dc "$man_dir/lfslamd.8.gz")
for section in SIGNALS ENVIRONMENT FILES; do
  grep -q "^\.SH $section" <<<"$roff" || fail "lfslamd.8 has no $section section"
done
echo "man pages: ${#first_line[@]} checked"
