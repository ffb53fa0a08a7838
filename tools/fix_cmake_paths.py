"""Rewrite the build machine's Python paths in the ROS wheels' CMake export files.

The PyPI ROS 2 wheels were built in a manylinux container whose Python lives in
``/opt/python/cp311-cp311``. Their ``*Export.cmake`` files hard-code that Python's include
directory and its numpy include directory; CMake's generate step fails on a machine without
them. This rewrites both to the running interpreter's paths. Running it again is a no-op.
"""

import pathlib
import sys
import sysconfig

import numpy

BUILD_PREFIX = "/opt/python/cp311-cp311"
BUILD_PYTHON_INCLUDE = f"{BUILD_PREFIX}/include/python3.11"
BUILD_NUMPY_INCLUDE = f"{BUILD_PREFIX}/lib/python3.11/site-packages/numpy/_core/include"


def main(prefix):
    """Rewrite every CMake file below ``prefix/share``; return the number changed."""
    replacements = (
        # The numpy path first: it is longer and starts with the bare prefix.
        (BUILD_NUMPY_INCLUDE, numpy.get_include()),
        (BUILD_PYTHON_INCLUDE, sysconfig.get_paths()["include"]),
    )
    changed = 0
    for path in pathlib.Path(prefix, "share").rglob("*.cmake"):
        text = path.read_text()
        if BUILD_PREFIX not in text:
            continue
        for old, new in replacements:
            text = text.replace(old, new)
        if BUILD_PREFIX in text:
            sys.exit(f"{path}: unexpected build path left after rewriting: {BUILD_PREFIX}")
        path.write_text(text)
        changed += 1
    return changed


if __name__ == "__main__":
    count = main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    print(f"fix_cmake_paths: rewrote {count} files")
