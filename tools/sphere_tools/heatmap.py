"""A heatmap of one AOV layer of an EXR written by `sphere render`: per-pixel march steps, stalled steps
(docs/precision.md), depth. Counts are drawn on a log scale when they span decades."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm

from . import exr
from .errors import UserError


def layer(path, channel: str) -> np.ndarray:
    """The channel as float64 (H, W); a missing channel is an error naming those the file has."""
    channels = exr.read(path)
    if channel not in channels:
        raise UserError(f"{path} has no channel {channel!r} (it has: {', '.join(sorted(channels))})")
    return channels[channel].astype(np.float64)


def summary(values: np.ndarray) -> dict:
    finite = values[np.isfinite(values)]
    return {
        "pixels": int(values.size),
        "nonzero": int(np.count_nonzero(finite)),
        "total": float(finite.sum()),
        "max": float(finite.max()) if finite.size else 0.0,
    }


def draw(values: np.ndarray, out, title: str) -> None:
    """Writes the heatmap PNG with a colour bar; zero (and non-finite) pixels are drawn black."""
    finite = np.where(np.isfinite(values), values, 0.0)
    positive = finite[finite > 0]
    log = positive.size > 0 and positive.max() / positive.min() >= 100
    h, w = values.shape
    fig, ax = plt.subplots(figsize=(max(4.0, min(12.0, w / 80)), max(2.5, min(8.0, h / 80)) + 0.6))
    cmap = plt.get_cmap("inferno").with_extremes(bad="black")
    shown = np.ma.masked_less_equal(finite, 0) if log else finite
    norm = LogNorm(vmin=positive.min(), vmax=positive.max()) if log else None
    im = ax.imshow(shown, cmap=cmap, norm=norm, interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
