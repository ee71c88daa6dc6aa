"""Rebuild highway.net.xml from the plain node/edge/connection XML with netconvert.

python -m spap.network.build [--output PATH]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from spap.network import NET_FILE, NETCONVERT_OPTIONS, SOURCES

_HEADER = re.compile(r"<!-- generated on .*?-->", re.DOTALL)


def netconvert_binary() -> str:
    """Path of netconvert: the eclipse-sumo wheel's, else one on PATH."""
    try:
        import sumo  # the eclipse-sumo wheel

        candidate = Path(sumo.SUMO_HOME) / "bin" / "netconvert"
        if candidate.exists():
            return str(candidate)
    except ImportError:
        pass
    found = shutil.which("netconvert")
    if found is None:
        raise RuntimeError("netconvert not found: install the 'eclipse-sumo' package")
    return found


def build(output: Path) -> None:
    """Run netconvert on the sources, writing ``output``."""
    args = [netconvert_binary()]
    for option, path in SOURCES.items():
        args += [f"--{option}", path.name]
    # the output named relative to the sources' folder: the header netconvert writes is the same everywhere
    target = os.path.relpath(output.resolve(), NET_FILE.parent)
    args += NETCONVERT_OPTIONS + ["--output-file", target, "--no-warnings", "true"]
    subprocess.run(args, check=True, cwd=NET_FILE.parent, capture_output=True, text=True)


def strip_header(net_xml: str) -> str:
    """The network text without netconvert's 'generated on' comment (which embeds a date)."""
    return _HEADER.sub("", net_xml)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--output", type=Path, default=NET_FILE)
    build(parser.parse_args(argv).output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
