#!/usr/bin/env python3
"""Writes the C++ example of each docs/api/<page>.md (its ```cpp block) to OUT/<page>.cpp, so
that the test suite compiles and runs every example the API pages show (tests/CMakeLists.txt).
A page with no block, or with more than one, is an error: each page shows one example.

    extract_examples.py OUT docs/api/core.md docs/api/model.md ...
"""
import pathlib
import re
import sys


def main(out, pages):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for page in map(pathlib.Path, pages):
        blocks = re.findall(r"^```cpp\n(.*?)^```", page.read_text(), re.S | re.M)
        if len(blocks) != 1:
            sys.exit(f"{page}: {len(blocks)} ```cpp blocks, expected one example")
        text = f"// Extracted from {page.name} by tests/docs/extract_examples.py.\n" + blocks[0]
        target = out / (page.stem + ".cpp")
        if not target.exists() or target.read_text() != text:  # unchanged: no rebuild
            target.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
