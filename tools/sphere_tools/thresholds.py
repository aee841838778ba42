"""Thresholds of the comparison of `sphere` (baseline engine, f64) with the committed references: the one place
they are set. tests/test_reference_scenes.py and `sphere-tools compare` use them.

MEASURED is the first honest measurement (2026-12-12, branch `reference` off main b6cf9a7): our render at the
reference's settings (320×180, 3×3 samples, hard shadows) against reference/NAME.exr, nothing tuned on either side
to get there. Both renderers are deterministic, so the same code gives exactly these figures again; the margins
below only absorb small legitimate changes (rounding order in the Rust engines, a library update of the
reference), and stay tight enough that a reflection depth off by one on reflective.json fails (it costs 2.8 dB of
PSNR and 27 % more pixels off by > 1/255), as do the other deliberately wrong variants of the tests.

Margins, per metric (m = measured):
- psnr, interior_psnr: m − 1 dB
- ssim, iou_min: 1 − 1.5·(1 − m)   (the deficit may grow by half)
- flip: 1.2·m
- frac_gt1, frac_gt8, interior_frac_gt8: 1.2·m + 2 pixels of the image (2 / 57600)

Change MEASURED only after a new honest measurement that follows a deliberate change of the scenes, the shading
document or the reference (and regenerate the references then: never to make a test pass). docs/reference.md
lists the figures and what they mean.
"""

from sphere_tools.metrics import SCORED

PIXELS = 320 * 180

MEASURED: dict[str, dict[str, float]] = {
    "bench96": {
        "psnr": 55.885,
        "ssim": 0.99994,
        "flip": 0.00063976,
        "frac_gt1": 0.00072917,
        "frac_gt8": 0.00046875,
        "iou_min": 0.99923,
        "interior_psnr": 58.43,
        "interior_frac_gt8": 0.00023901,
    },
    "box": {
        "psnr": 65.67,
        "ssim": 0.99997,
        "flip": 0.00060204,
        "frac_gt1": 0.00022569,
        "frac_gt8": 8.6806e-05,
        "iou_min": 1.0,
        "interior_psnr": 74.622,
        "interior_frac_gt8": 0.0,
    },
    "boxframe": {
        "psnr": 57.84,
        "ssim": 0.99993,
        "flip": 0.0009888,
        "frac_gt1": 0.0012674,
        "frac_gt8": 0.00050347,
        "iou_min": 0.99908,
        "interior_psnr": 59.17,
        "interior_frac_gt8": 0.00018354,
    },
    "cone": {
        "psnr": 62.654,
        "ssim": 0.99996,
        "flip": 0.00056712,
        "frac_gt1": 0.00024306,
        "frac_gt8": 0.00010417,
        "iou_min": 1.0,
        "interior_psnr": 63.981,
        "interior_frac_gt8": 5.3175e-05,
    },
    "mandelbulb": {
        "psnr": 29.204,
        "ssim": 0.97118,
        "flip": 0.02758,
        "frac_gt1": 0.092135,
        "frac_gt8": 0.073351,
        "iou_min": 0.99259,
        "interior_psnr": 29.478,
        "interior_frac_gt8": 0.067747,
    },
    "octahedron": {
        "psnr": 61.376,
        "ssim": 0.99995,
        "flip": 0.00057904,
        "frac_gt1": 0.00026042,
        "frac_gt8": 0.00019097,
        "iou_min": 0.99931,
        "interior_psnr": 61.964,
        "interior_frac_gt8": 0.00012381,
    },
    "plane": {
        "psnr": 67.762,
        "ssim": 0.99996,
        "flip": 0.00056714,
        "frac_gt1": 0.0003125,
        "frac_gt8": 5.2083e-05,
        "iou_min": 0.99996,
        "interior_psnr": 75.32,
        "interior_frac_gt8": 0.0,
    },
    "reflective": {
        "psnr": 51.756,
        "ssim": 0.99966,
        "flip": 0.0023089,
        "frac_gt1": 0.0047396,
        "frac_gt8": 0.0022569,
        "iou_min": 0.9978,
        "interior_psnr": 52.991,
        "interior_frac_gt8": 0.0015827,
    },
    "showcase": {
        "psnr": 34.935,
        "ssim": 0.98965,
        "flip": 0.0094673,
        "frac_gt1": 0.021858,
        "frac_gt8": 0.017674,
        "iou_min": 0.95063,
        "interior_psnr": 36.403,
        "interior_frac_gt8": 0.012174,
    },
    "soft_shadows": {
        "psnr": 54.665,
        "ssim": 0.99993,
        "flip": 0.001026,
        "frac_gt1": 0.0010069,
        "frac_gt8": 0.00067708,
        "iou_min": 0.999,
        "interior_psnr": 58.586,
        "interior_frac_gt8": 0.00034748,
    },
    "sphere": {
        "psnr": 59.644,
        "ssim": 0.99994,
        "flip": 0.00079107,
        "frac_gt1": 0.00055556,
        "frac_gt8": 0.00029514,
        "iou_min": 0.99969,
        "interior_psnr": 63.133,
        "interior_frac_gt8": 0.00010636,
    },
    "torus": {
        "psnr": 56.824,
        "ssim": 0.9999,
        "flip": 0.00085727,
        "frac_gt1": 0.00048611,
        "frac_gt8": 0.00036458,
        "iou_min": 0.99971,
        "interior_psnr": 60.627,
        "interior_frac_gt8": 7.1564e-05,
    },
}


def _threshold(name: str, m: float) -> float:
    if name in ("psnr", "interior_psnr"):
        return m - 1.0
    if name in ("ssim", "iou_min"):
        return 1.0 - 1.5 * (1.0 - m)
    if name == "flip":
        return 1.2 * m
    return 1.2 * m + 2.0 / PIXELS


THRESHOLDS: dict[str, dict[str, float]] = {
    scene: {name: _threshold(name, m) for name, m in figures.items()} for scene, figures in MEASURED.items()
}


def check(scene: str, m: dict) -> list[str]:
    """Lines describing every threshold `m` misses (empty: within thresholds)."""
    failures = []
    for name, bound in THRESHOLDS[scene].items():
        value = m[name]
        bad = value < bound if SCORED[name] > 0 else value > bound
        if bad:
            sense = ">=" if SCORED[name] > 0 else "<="
            failures.append(f"{name} = {value:.6g}, needs {sense} {bound:.6g}")
    return failures
