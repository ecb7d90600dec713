"""Rewrite the build host's Python paths baked into the ROS 2 wheels.

The PyPI wheels of ROS 2 Jazzy were built in a manylinux container whose
CPython lived in ``/opt/python/cp3XX-cp3XX``. Their exported CMake files and
ament resource index still name it: the Python include directory, numpy's
include directory under that site-packages, and the install prefix. rosidl
generation for our own messages fails at CMake generate time unless these
point at this venv and its interpreter. Idempotent.
"""
from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path


def main(venv: Path) -> int:
    venv = venv.resolve()
    ver = f"{sys.version_info.major}.{sys.version_info.minor}"
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    host = f"/opt/python/{tag}-{tag}"
    include = sysconfig.get_paths()["include"]
    site = venv / "lib" / f"python{ver}" / "site-packages"
    pattern = re.compile(re.escape(host) + r"(/include/python[0-9.]+|/lib/python[0-9.]+/site-packages)?")

    def repl(m: re.Match[str]) -> str:
        tail = m.group(1) or ""
        if tail.startswith("/include"):
            return include
        if tail.startswith("/lib"):
            return str(site)
        return str(venv)

    roots = [venv / "share", venv / "lib" / "cmake"]
    changed = 0
    for root in roots:
        if not root.is_dir():
            continue
        for path in root.rglob("*"):
            if not path.is_file() or path.is_symlink():
                continue
            if path.suffix not in {".cmake", ""} and "resource_index" not in path.parts:
                continue
            try:
                text = path.read_text()
            except (UnicodeDecodeError, OSError):
                continue
            if host not in text:
                continue
            path.write_text(pattern.sub(repl, text))
            changed += 1
    print(f"fix_cmake_paths: rewrote {changed} files ({host} -> {venv}, include {include})")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)))
