"""Checks of written figures: a PNG that decodes, of a sensible size, with content."""

from __future__ import annotations

import numpy as np


def assert_figure(path, min_size=(400, 300), min_ink=0.01) -> None:
    """``path`` decodes as a PNG at least ``min_size`` (width, height) pixels, and at
    least ``min_ink`` of its pixels are not background (white)."""
    import matplotlib.image

    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    image = matplotlib.image.imread(path)
    height, width = image.shape[:2]
    assert width >= min_size[0] and height >= min_size[1], \
        f"{path}: {width} x {height} pixels, expected at least {min_size}"
    rgb = image[..., :3]
    ink = float(np.mean(np.any(rgb < 0.9, axis=-1)))
    assert ink >= min_ink, f"{path}: only {100 * ink:.2f} % of the pixels are drawn"
