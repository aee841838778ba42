"""Image-error metrics between a `sphere` render and the reference, both EXR with the channels of shading.md §8.

Every figure is computed on the whole image. Beside it, the same figure is split into the *edge band* (pixels
whose 3×3 neighbourhood holds more than one object id, in either image) and the *interior* (all other pixels):
sphere tracing and meshes disagree on silhouette pixels for known reasons (shading.md §11), and the split shows
whether a difference is there or in the surfaces. Nothing is masked out of the full-image figures.
"""

import json
import math

import numpy as np

from sphere_tools import exr
from sphere_tools.errors import UserError

PSNR_CAP = 100.0  # dB, reported for identical images (the true value is +inf, which JSON cannot hold)
IOU_MIN_PIXELS = 100  # objects covering fewer pixels (union of both images) are listed but not in iou_min


def tonemap_bytes(linear: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """The 8-bit sRGB tone map of shading.md section 8, round half up."""
    x = np.clip(linear.astype(np.float64) * exposure, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.floor(255.0 * s + 0.5).astype(np.uint8)


def edge_band(*id_layers: np.ndarray) -> np.ndarray:
    """Pixels whose 3×3 neighbourhood (clipped at the border) holds more than one object id in any layer."""
    band = np.zeros(id_layers[0].shape, dtype=bool)
    for ids in id_layers:
        padded = np.pad(ids, 1, mode="edge")
        h, w = ids.shape
        lo, hi = ids.copy(), ids.copy()
        for dy in range(3):
            for dx in range(3):
                win = padded[dy : dy + h, dx : dx + w]
                lo = np.minimum(lo, win)
                hi = np.maximum(hi, win)
        band |= lo != hi
    return band


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    if a.size == 0:
        return PSNR_CAP
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return PSNR_CAP if mse == 0 else min(PSNR_CAP, 10.0 * math.log10(255.0**2 / mse))


def _fractions(diff: np.ndarray, where: np.ndarray) -> tuple[float, float]:
    n = int(where.sum())
    if n == 0:
        return 0.0, 0.0
    return float((diff[where] > 1).sum() / n), float((diff[where] > 8).sum() / n)


def compare_channels(ours: dict, ref: dict, exposure: float = 1.0):
    """(metrics dict, maps) for two images given as EXR channel dicts."""
    import flip_evaluator
    from skimage.metrics import structural_similarity

    if ours["R"].shape != ref["R"].shape:
        (h, w), (rh, rw) = ours["R"].shape, ref["R"].shape
        raise UserError(
            f"image sizes differ: ours {w}x{h}, the reference {rw}x{rh}; render at the reference's size "
            f"(sphere render ... --size {rw}x{rh}; reference/manifest.json has each reference's size and spp)"
        )
    a = tonemap_bytes(exr.rgb(ours), exposure)
    b = tonemap_bytes(exr.rgb(ref), exposure)
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1)
    ids_a = np.rint(ours["object_id"]).astype(np.int64)
    ids_b = np.rint(ref["object_id"]).astype(np.int64)
    band = edge_band(ids_a, ids_b)
    interior = ~band
    everywhere = np.ones_like(band)

    # The error values themselves (applyMagma=False): the default returns the magma-coloured picture.
    ldr_ref, ldr_ours = b.astype(np.float32) / 255.0, a.astype(np.float32) / 255.0
    flip_map, flip_mean, _ = flip_evaluator.evaluate(ldr_ref, ldr_ours, "LDR", applyMagma=False)
    flip_map = np.asarray(flip_map, dtype=np.float64).reshape(a.shape[:2])

    ious = {}
    for obj in sorted(set(np.unique(ids_a)) | set(np.unique(ids_b))):
        if obj < 0:
            continue
        in_a, in_b = ids_a == obj, ids_b == obj
        union = int((in_a | in_b).sum())
        ious[str(obj)] = {"iou": float((in_a & in_b).sum() / union), "pixels": union}
    counted = [v["iou"] for v in ious.values() if v["pixels"] >= IOU_MIN_PIXELS]

    m = {
        "width": int(a.shape[1]),
        "height": int(a.shape[0]),
        "psnr": psnr(a, b),
        "ssim": float(structural_similarity(a, b, channel_axis=2, data_range=255)),
        "flip": float(flip_mean),
        "frac_gt1": _fractions(diff, everywhere)[0],
        "frac_gt8": _fractions(diff, everywhere)[1],
        "max_diff": int(diff.max()),
        "id_mismatch": float((ids_a != ids_b).mean()),
        "iou_min": float(min(counted)) if counted else 1.0,
        "iou": ious,
        "edge_band_fraction": float(band.mean()),
        "interior_psnr": psnr(a[interior], b[interior]),
        "interior_flip": float(flip_map[interior].mean()) if interior.any() else 0.0,
        "interior_frac_gt1": _fractions(diff, interior)[0],
        "interior_frac_gt8": _fractions(diff, interior)[1],
        "band_psnr": psnr(a[band], b[band]),
        "band_flip": float(flip_map[band].mean()) if band.any() else 0.0,
        "band_frac_gt1": _fractions(diff, band)[0],
        "band_frac_gt8": _fractions(diff, band)[1],
    }
    maps = {"ours": a, "reference": b, "diff": diff, "flip": flip_map, "band": band}
    return m, maps


def compare_files(ours_path, ref_path, exposure: float = 1.0):
    return compare_channels(exr.read(ours_path), exr.read(ref_path), exposure)


# The figures that have thresholds, with the direction that is better: +1 means larger is better.
SCORED = {
    "psnr": +1,
    "ssim": +1,
    "flip": -1,
    "frac_gt1": -1,
    "frac_gt8": -1,
    "iou_min": +1,
    "interior_psnr": +1,
    "interior_frac_gt8": -1,
}


def write_maps(maps: dict, out_dir, stem: str = "") -> dict:
    """PNG files of both images, the diff heatmap and the FLIP map; returns their file names."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import colormaps
    from PIL import Image

    out = {}
    for key in ("ours", "reference"):
        out[key] = f"{stem}{key}.png"
        Image.fromarray(maps[key]).save(out_dir / out[key])
    # Largest channel difference in 8-bit steps, 0 → black, ≥ 32 → brightest.
    heat = colormaps["inferno"](np.clip(maps["diff"] / 32.0, 0.0, 1.0))[..., :3]
    out["diff"] = f"{stem}diff.png"
    Image.fromarray((heat * 255).astype(np.uint8)).save(out_dir / out["diff"])
    flip = colormaps["magma"](np.clip(maps["flip"], 0.0, 1.0))[..., :3]
    out["flip"] = f"{stem}flip.png"
    Image.fromarray((flip * 255).astype(np.uint8)).save(out_dir / out["flip"])
    band = np.where(maps["band"][..., None], np.array([255, 80, 0], np.uint8), maps["reference"] // 3)
    out["band"] = f"{stem}band.png"
    Image.fromarray(band.astype(np.uint8)).save(out_dir / out["band"])
    return out


def write_html(
    path, metrics: dict, images: dict, title: str, verdict: list | None = None, differ: list | None = None
) -> None:
    """The report page; `differ` lists the settings in which the two images were made differently."""
    import html as escape

    rows = "\n".join(
        f"<tr><td>{k}</td><td>{v:.6g}</td></tr>" if isinstance(v, float) else f"<tr><td>{k}</td><td>{v}</td></tr>"
        for k, v in metrics.items()
        if k != "iou"
    )
    iou_rows = "\n".join(
        f"<tr><td>object {k}</td><td>{v['iou']:.4f}</td><td>{v['pixels']}</td></tr>"
        for k, v in metrics.get("iou", {}).items()
    )
    verdict_html = ""
    if verdict is not None:
        verdict_html = "<p><b>within thresholds</b></p>" if not verdict else "<p><b>FAILS:</b></p><ul>"
        verdict_html += "".join(f"<li>{line}</li>" for line in verdict) + ("</ul>" if verdict else "")
    if differ:
        items = "".join(f"<li>{escape.escape(line)}</li>" for line in differ)
        verdict_html = f"<p><b>Not rendered alike</b> (the figures compare different renders):</p><ul>{items}</ul>" + (
            verdict_html
        )
    figure = "".join(
        f'<figure><img src="{images[k]}"><figcaption>{cap}</figcaption></figure>'
        for k, cap in [
            ("ours", "ours (sphere)"),
            ("reference", "reference (Mitsuba/Dr.Jit)"),
            ("diff", "largest channel difference, 8-bit steps (black 0, bright ≥ 32)"),
            ("flip", "FLIP error map"),
            ("band", "edge band (orange)"),
        ]
    )
    html = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;margin:1em}} figure{{display:inline-block;margin:0.3em}}
img{{image-rendering:pixelated;width:480px}} td{{padding:0 0.8em}} table{{border-collapse:collapse}}
tr:nth-child(even){{background:#eee}}</style></head>
<body><h1>{title}</h1>{verdict_html}<div>{figure}</div>
<h2>Metrics</h2><table>{rows}</table>
<h2>Silhouette IoU per object</h2><table><tr><th></th><th>IoU</th><th>pixels (union)</th></tr>{iou_rows}</table>
<p>See docs/reference.md for what each figure means.</p></body></html>
"""
    path.write_text(html)


def dump(metrics: dict, path) -> None:
    path.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
