"""The C++ suite's own registration: every Catch2 test case reaches ctest."""
import glob
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_no_catch2_test_name_holds_a_semicolon():
    # catch_discover_tests hands the names to CMake as lists: a ';' splits one test into
    # filters that match nothing, and ctest reports them passed without running anything.
    bad = []
    for path in glob.glob(os.path.join(ROOT, "tests", "**", "*.cpp"), recursive=True):
        text = open(path, encoding="utf-8").read()
        for name in re.findall(r'TEST_CASE\(\s*"((?:[^"\\]|\\.)*)"', text):
            if ";" in name:
                bad.append("%s: %s" % (os.path.relpath(path, ROOT), name))
    assert bad == []
