"""Reading and writing EXR files with the channel names of `sphere render` (docs/shading.md section 8)."""

from pathlib import Path

import numpy as np
import OpenEXR


def read(path) -> dict:
    """Channel name → float32 array (H, W). R, G and B stay separate (OpenEXR 3.5 merges them otherwise). A file
    that is missing raises FileNotFoundError; one that OpenEXR cannot read, a UserError naming it."""
    from sphere_tools.errors import UserError

    if not Path(path).is_file():
        raise FileNotFoundError(2, "No such file or directory", str(path))
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            return {name: np.asarray(ch.pixels, dtype=np.float32) for name, ch in f.channels().items()}
    except Exception as e:  # noqa: BLE001 (OpenEXR raises a bare Exception for a malformed file)
        raise UserError(f"{path}: not an EXR image OpenEXR can read ({e})") from None


def write(path, channels: dict, attributes: dict | None = None, lossless: bool = False) -> None:
    """PXR24 compression by default: float32 rounded to 24 bits (relative error below 2e-5, far under 1/255
    after the tone map; small integers such as object ids and ±inf exact), a third of ZIP's size. `lossless`
    writes ZIP."""
    compression = OpenEXR.ZIP_COMPRESSION if lossless else OpenEXR.PXR24_COMPRESSION
    header = {"compression": compression, "type": OpenEXR.scanlineimage}
    header.update(attributes or {})
    data = {name: np.ascontiguousarray(v, dtype=np.float32) for name, v in channels.items()}
    with OpenEXR.File(header, data) as f:
        f.write(str(path))


def rgb(channels: dict) -> np.ndarray:
    """Linear RGB as float64 (H, W, 3)."""
    return np.stack([channels[c].astype(np.float64) for c in "RGB"], axis=-1)
