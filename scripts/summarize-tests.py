#!/usr/bin/env python3
"""Prints the per-test results of one or more `meson test` runs and one closing
line "N passed, M failed[, K skipped]" summed over all of them.

GoogleTest executables (protocol gtest) count one per test case, read from
meson's aggregated JUnit report; other tests count one each.  A test whose
process failed (crash, timeout) without a failing case counts one failure
more.  Each --failed NAME (a tree that did not build, say) counts one failure.
Usage: summarize-tests.py [--failed NAME]... LOGDIR...   (LOGDIR: BUILDDIR/meson-logs;
with several, each test line names its build dir).  Exit 1 on any failure."""
import json
import os
import re
import sys
import xml.etree.ElementTree as ET


def case_counts(junit_path):
    """{meson test name: [passed, failed, skipped]} for GoogleTest cases."""
    counts = {}
    try:
        with open(junit_path, "rb") as f:
            text = f.read().decode("utf-8", "replace")
        # Captured output can hold control characters (libcamera's ANSI colours in the
        # VM tests), which XML 1.0 forbids: without this the whole report is lost and
        # every GoogleTest executable counts as one test.
        text = re.sub(r"[\x00-\x08\x0b\x0c\x0e-\x1f]", "?", text)
        root = ET.fromstring(text)
    except (OSError, ET.ParseError):
        return counts
    for suite in root.iter("testsuite"):
        name = suite.get("name", "")
        # gtest suites are named "<project>.<meson test name>.<gtest suite>"
        parts = name.split(".", 1)
        if len(parts) < 2 or " / " not in parts[1]:
            continue
        test = parts[1].rsplit(".", 1)[0]
        c = counts.setdefault(test, [0, 0, 0])
        for case in suite.iter("testcase"):
            if case.find("failure") is not None or case.find("error") is not None:
                c[1] += 1
            elif case.find("skipped") is not None or case.get("status") == "notrun":
                c[2] += 1
            else:
                c[0] += 1
    return counts


def summarize(logdir, label):
    """Prints one line per test of one meson-logs dir; returns [passed, failed, skipped]."""
    cases = case_counts(os.path.join(logdir, "testlog.junit.xml"))
    total = [0, 0, 0]
    try:
        log = open(os.path.join(logdir, "testlog.json"))
    except OSError as e:
        print(f"  ERROR    {label}no test log ({e})")
        return [0, 1, 0]
    with log:
        for line in log:
            t = json.loads(line)
            name, result = t.get("name", "?"), t.get("result", "ERROR")
            c = list(cases.get(name, [0, 0, 0]))
            if sum(c) == 0:
                c = [1, 0, 0] if result == "OK" else [0, 0, 1] if result == "SKIP" else [0, 1, 0]
            elif result not in ("OK", "SKIP") and c[1] == 0:
                c[1] = 1  # the process failed although no case did (crash, timeout)
            total = [a + b for a, b in zip(total, c)]
            extra = f", {c[2]} skipped" if c[2] else ""
            print(f"  {result:8s} {label}{name}: {c[0]} passed, {c[1]} failed{extra}")
    return total


def main(argv):
    failed_names, logdirs = [], []
    args = iter(argv)
    for a in args:
        if a == "--failed":
            failed_names.append(next(args, "?"))
        else:
            logdirs.append(a)
    if not logdirs and not failed_names:
        print(__doc__, file=sys.stderr)
        return 2
    passed = failed = skipped = 0
    for logdir in logdirs:
        # With several trees, name each one: build/meson-logs -> "build: ".
        label = os.path.basename(os.path.dirname(os.path.abspath(logdir))) + ": " \
            if len(logdirs) > 1 else ""
        p, f, s = summarize(logdir, label)
        passed, failed, skipped = passed + p, failed + f, skipped + s
    for name in failed_names:
        print(f"  FAIL     {name}")
        failed += 1
    tail = f", {skipped} skipped" if skipped else ""
    print(f"{passed} passed, {failed} failed{tail}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
