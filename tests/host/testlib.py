"""Shared helpers of the host tests: counted checks and a summary exit."""
import sys

failures = 0
checks = 0


def check(cond, what):
    """Counts a check; prints what failed."""
    global failures, checks
    checks += 1
    if not cond:
        failures += 1
        print("FAIL:", what)


def finish(name):
    print("%s: %d checks, %d failed" % (name, checks, failures))
    sys.exit(1 if failures else 0)
