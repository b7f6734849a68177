# SPDX-License-Identifier: GPL-3.0-or-later
"""docs/deploy.md's file table against the packages' file lists, both ways: every row's files are
in its package, every packaged file is in a row of its package. Paths may hold {a,b}, * and end
in / (everything below). Usage: check_file_table.py DEPLOY_MD LIST_DIR (LIST_DIR/PACKAGE.txt: one
packaged path a line). Exit 1 with the differences."""
import fnmatch
import re
import sys


def expand(pattern):
    """/a/{b,c}/d -> [/a/b/d, /a/c/d]"""
    m = re.search(r"\{([^{}]*)\}", pattern)
    if not m:
        return [pattern]
    return [q for alt in m.group(1).split(",")
            for q in expand(pattern[:m.start()] + alt + pattern[m.end():])]


def covers(pattern, path):
    return path.startswith(pattern) if pattern.endswith("/") else fnmatch.fnmatchcase(path, pattern)


text = open(sys.argv[1]).read()
start = text.index("| package | file | what |")
rows = re.findall(r"^\| `([a-z0-9.+-]+)` \| ([^|]+) \|", text[start:], re.M)
table = {}
for package, cell in rows:
    table.setdefault(package, []).extend(q for p in re.findall(r"`(/[^`]+)`", cell) for q in expand(p))
bad = []
for package, patterns in sorted(table.items()):
    try:
        files = open("%s/%s.txt" % (sys.argv[2], package)).read().split()
    except OSError:
        bad.append("%s: a row for a package that was not built" % package)
        continue
    bad += ["%s: no file matches %s" % (package, p) for p in patterns if not any(covers(p, f) for f in files)]
    bad += ["%s: %s is in no row" % (package, f) for f in files if not any(covers(p, f) for p in patterns)]
if bad:
    print("\n".join(bad))
    sys.exit(1)
print("docs/deploy.md's file table: %d rows for %d packages, every file" % (len(rows), len(table)))
