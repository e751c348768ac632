#!/usr/bin/env python3
"""CTest driver of examples/taunton_coverage.py: runs it (non-interactive backend, coarser receivers) and checks that
the PNG it writes exists, decodes, has the figure's size and is not blank."""
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import numpy as np  # noqa: E402


def main():
    example, png = sys.argv[1], sys.argv[2]
    os.makedirs(os.path.dirname(png), exist_ok=True)
    if os.path.exists(png):
        os.remove(png)
    env = dict(os.environ, MPLBACKEND="Agg")
    subprocess.run([sys.executable, example, "--out", png, "--grid-spacing", "6"], check=True, env=env)
    assert os.path.getsize(png) > 50_000, f"{png}: only {os.path.getsize(png)} bytes"
    img = mpimg.imread(png)
    assert img.shape[0] > 400 and img.shape[1] > 1200, img.shape
    rgb = img[..., :3]
    # Not blank: many distinct colours (the viridis map, the paths), and a map that is not one colour.
    colours = np.unique((rgb.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert len(colours) > 200, f"only {len(colours)} colours"
    left = rgb[:, : rgb.shape[1] // 3]
    assert left.std() > 0.05
    print(f"{png}: {img.shape[1]} x {img.shape[0]} px, {len(colours)} colours")


if __name__ == "__main__":
    main()
