"""Render a recording with rerun's own viewer, headless, to a PNG (for the docs).

    python -m spap.tools.screenshot FILE.rrd OUT.png [--wait-s 15]

A headless viewer is spawned and driven through rerun's viewer-control API: it opens the recording,
waits until the data has loaded and drawn and the start-up notifications have gone (``--wait-s``),
then saves the screenshot (1920x1080). Needs a Vulkan driver (Debian: mesa-vulkan-drivers).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

WAIT_S = 15.0  # [s] ours: the software rasterizer draws every plot and the start-up toasts expire by then
PORT = 9897  # the headless viewer's gRPC port (not rerun's default 9876, so a user's own viewer is left alone)


def drawn_pixels(png: Path) -> int:
    """Number of saturated (coloured) pixels: lines and boxes, not the grey UI."""
    import matplotlib.image as mpimg

    image = mpimg.imread(str(png))[..., :3]
    return int(((image.max(axis=2) - image.min(axis=2)) > 0.3).sum())


def render(recording: Path, out: Path, wait_s: float = WAIT_S, port: int = PORT) -> int:
    """Screenshot of ``recording`` in a headless viewer into ``out``; returns its drawn-pixel count."""
    from rerun.experimental import ViewerClient

    bin_dir = str(Path(sys.executable).parent)  # the venv's rerun executable
    os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    out.parent.mkdir(parents=True, exist_ok=True)
    viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True)
    try:
        viewer.open(str(Path(recording).resolve()))
        time.sleep(wait_s)
        viewer.save_screenshot(str(out.resolve()))
    finally:
        viewer.quit()
    return drawn_pixels(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--wait-s", type=float, default=WAIT_S)
    args = parser.parse_args(argv)
    score = render(args.recording, args.out, args.wait_s)
    print(f"wrote {args.out} ({score} drawn pixels)")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
