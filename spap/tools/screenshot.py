"""Render a recording with rerun's own viewer, headless, to a PNG (for the README).

    python -m spap.tools.screenshot FILE.rrd OUT.png [--tries 6]

The headless viewer sometimes saves its screenshot before every plot has drawn
(software Vulkan is slow), so this renders a few times and keeps the frame with
the most drawn content. Needs a Vulkan driver (Debian: mesa-vulkan-drivers).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def drawn_pixels(png: Path) -> int:
    """Number of saturated (coloured) pixels: lines and boxes, not the grey UI."""
    import matplotlib.image as mpimg

    image = mpimg.imread(str(png))[..., :3]
    return int(((image.max(axis=2) - image.min(axis=2)) > 0.3).sum())


def render(recording: Path, out: Path, tries: int = 6, size: str = "1600x1000") -> int:
    """Best of ``tries`` headless renders of ``recording`` into ``out``; returns its drawn-pixel count."""
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    best, best_score = None, -1
    with tempfile.TemporaryDirectory() as tmp:
        for attempt in range(tries):
            shot = Path(tmp) / f"shot{attempt}.png"
            subprocess.run([viewer, str(recording), "--headless", "--window-size", size, "--screenshot-to", str(shot)],
                           check=True, capture_output=True, timeout=180)
            score = drawn_pixels(shot)
            if score > best_score:
                best, best_score = shot, score
        assert best is not None
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(best, out)
    return best_score


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--tries", type=int, default=6)
    args = parser.parse_args(argv)
    score = render(args.recording, args.out, args.tries)
    print(f"wrote {args.out} ({score} drawn pixels, best of {args.tries})")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
