#!/usr/bin/env python3
"""The layering check: no folder includes a header from a layer above it.

The layers, lowest first (docs/architecture.md draws them):

    common < clock < bus < robot < dbc < firmware < trace < sim < host < tools

A source file in folder F may include `"X/..."` only when X is F or below F.
Includes of the build tree's generated headers (`dbc/vcanoid_protocol.h`)
count as dbc. tests/ may include anything.

  check_layers.py ROOT          check the tree at ROOT; exit 1 and name every
                                offending file:line when a layer is broken
  check_layers.py --self-test   check that a broken tree is caught
"""
import os
import re
import sys
import tempfile

LAYERS = ["common", "clock", "bus", "robot", "dbc", "firmware", "trace", "sim", "host", "tools"]
RANK = {name: i for i, name in enumerate(LAYERS)}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"/]+)/')
SOURCES = (".h", ".hh", ".hpp", ".cc", ".cpp")


def violations(root):
    found = []
    for layer in LAYERS:
        top = os.path.join(root, layer)
        for dirpath, _, files in os.walk(top):
            for name in sorted(files):
                if not name.endswith(SOURCES):
                    continue
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8", errors="replace") as f:
                    for lineno, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if m and m.group(1) in RANK and RANK[m.group(1)] > RANK[layer]:
                            rel = os.path.relpath(path, root)
                            found.append(f"{rel}:{lineno}: {layer}/ includes {m.group(1)}/, a higher layer "
                                         f"({' < '.join(LAYERS)})")
    return found


def self_test():
    with tempfile.TemporaryDirectory() as root:
        os.makedirs(os.path.join(root, "bus"))
        os.makedirs(os.path.join(root, "sim"))
        with open(os.path.join(root, "sim", "ok.cc"), "w") as f:
            f.write('#include "bus/frame.h"\n')
        if violations(root):
            print("self-test: a sim/ file including bus/ was reported")
            return 1
        with open(os.path.join(root, "bus", "bad.cc"), "w") as f:
            f.write('#include <cstdio>\n#include "sim/plant.h"\n')
        got = violations(root)
        if len(got) != 1 or "bus/bad.cc:2" not in got[0]:
            print("self-test: bus/ including sim/ was not reported as bus/bad.cc:2:", got)
            return 1
    print("self-test: ok")
    return 0


def main(argv):
    if len(argv) == 2 and argv[1] == "--self-test":
        return self_test()
    if len(argv) != 2 or argv[1].startswith("-"):
        print(__doc__.strip())
        return 2
    found = violations(argv[1])
    for v in found:
        print(v)
    if found:
        print(f"{len(found)} include(s) break the layering")
        return 1
    print("layering: ok (" + " < ".join(LAYERS) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
