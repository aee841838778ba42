"""The image metrics on images whose answers are known."""

import numpy as np

from sphere_tools import metrics


def _channels(rgb, ids):
    ch = {c: rgb[..., k].astype(np.float32) for k, c in enumerate("RGB")}
    ch["object_id"] = ids.astype(np.float32)
    return ch


def test_tone_map_checks_of_the_shading_document():
    got = metrics.tonemap_bytes(np.array([0.5, 0.002, 1.0, 3.0, 0.0, -1.0]))
    assert got.tolist() == [188, 7, 255, 255, 0, 0]
    assert metrics.tonemap_bytes(np.array([0.25]), exposure=2.0).tolist() == [188]


def test_identical_images():
    rng = np.random.default_rng(0)
    rgb = rng.uniform(0, 1, (40, 60, 3))
    ids = np.zeros((40, 60))
    ids[10:30, 20:40] = 1
    m, _ = metrics.compare_channels(_channels(rgb, ids), _channels(rgb, ids))
    assert m["psnr"] == metrics.PSNR_CAP and m["flip"] == 0.0 and m["frac_gt1"] == 0.0
    assert m["iou"]["0"]["iou"] == 1.0 and m["iou"]["1"]["iou"] == 1.0 and m["ssim"] > 0.9999
    # The band is the square's outline: the pixels with another id among their 8 neighbours.
    assert m["edge_band_fraction"] == (22 * 22 - 18 * 18) / (40 * 60)


def test_a_shifted_square():
    rgb = np.zeros((40, 60, 3))
    ids = np.full((40, 60), -1)
    rgb2, ids2 = rgb.copy(), ids.copy()
    rgb[10:30, 20:40] = 0.5
    ids[10:30, 20:40] = 0
    rgb2[10:30, 22:42] = 0.5
    ids2[10:30, 22:42] = 0
    m, maps = metrics.compare_channels(_channels(rgb, ids), _channels(rgb2, ids2))
    assert m["iou"]["0"]["iou"] == 18 * 20 / (22 * 20)
    assert m["frac_gt8"] == 2 * 2 * 20 / (40 * 60)
    # Every differing pixel is on the silhouette, so inside the band; the interior is untouched.
    assert m["interior_frac_gt1"] == 0.0 and m["band_frac_gt8"] > 0
    assert maps["diff"].max() == 188


def test_a_colour_change_in_the_interior():
    rgb = np.full((30, 30, 3), 0.2)
    ids = np.zeros((30, 30))
    rgb2 = rgb.copy()
    rgb2[5:10, 5:10] = 0.3
    m, _ = metrics.compare_channels(_channels(rgb, ids), _channels(rgb2, ids))
    assert m["edge_band_fraction"] == 0 and m["interior_frac_gt8"] == 25 / 900 and m["psnr"] < 40


def test_band_and_interior_split_the_full_figures():
    rng = np.random.default_rng(1)
    rgb = rng.uniform(0, 1, (40, 50, 3))
    ids = np.zeros((40, 50))
    ids[5:25, 10:30] = 1
    rgb2 = np.clip(rgb + rng.normal(0, 0.02, rgb.shape), 0, 1)
    m, maps = metrics.compare_channels(_channels(rgb, ids), _channels(rgb2, ids))
    band = m["edge_band_fraction"]
    assert np.isclose(maps["flip"].mean(), m["flip"], rtol=1e-5)  # the map holds FLIP values, not colours
    assert np.isclose(band * m["band_flip"] + (1 - band) * m["interior_flip"], m["flip"], rtol=1e-5)
    assert np.isclose(band * m["band_frac_gt1"] + (1 - band) * m["interior_frac_gt1"], m["frac_gt1"])
