"""The pass/fail bookkeeping of the Python end-to-end tests: check() each expectation, then
finish() prints the counts and exits 1 if any failed."""
import sys

_passed = _failed = 0


def check(cond, what):
    global _passed, _failed
    if cond:
        _passed += 1
    else:
        _failed += 1
        print("FAIL:", what)


def finish():
    print("%d checks passed, %d failed" % (_passed, _failed))
    sys.exit(1 if _failed else 0)
