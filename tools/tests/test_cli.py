"""The `sphere-tools` verbs as a newcomer runs them: reference, then compare --html, with exit codes."""

import json

from sphere_tools import cli, exr, ours, references

TINY = {
    "camera": {"fov": 40, "position": [0, 1, -6], "rotation": [-10, 0, 0]},
    "pointlight": {"position": [3, 5, -3], "emission": [6, 6, 6]},
    "objects": [
        {"kind": "plane", "position": [0, 0, 0], "params": {"normal": [0, 1, 0], "displacement": -1}},
        {"kind": "torus", "position": [0, 0, 0], "rotation": [60, 0, 20], "params": {"r1": 1, "r2": 0.35}},
    ],
    "render": {"width": 64, "height": 36, "shadows": "soft"},
}


def test_reference_then_compare_html(sphere_bin, tmp_path, capsys):
    scene = tmp_path / "tiny.json"
    scene.write_text(json.dumps(TINY))
    ref = tmp_path / "tiny.ref.exr"
    assert cli.main(["reference", str(scene), "--spp", "2", "-o", str(ref)]) == 0
    assert "soft shadows have no ray-traced equivalent" in capsys.readouterr().out
    ch = exr.read(ref)
    assert {"R", "G", "B", "depth", "normal.X", "normal.Y", "normal.Z", "object_id"} <= set(ch)
    assert ch["R"].shape == (36, 64) and set(ch["object_id"].ravel().tolist()) == {-1.0, 0.0, 1.0}

    mine = tmp_path / "tiny.exr"
    ours.render(scene, mine, spp=2, shadows="hard")
    out = tmp_path / "report"
    assert cli.main(["compare", str(mine), str(ref), "--html", "--out", str(out)]) == 0
    for name in ("index.html", "metrics.json", "diff.png", "flip.png", "ours.png", "reference.png"):
        assert (out / name).stat().st_size > 0, name
    m = json.loads((out / "metrics.json").read_text())
    assert m["psnr"] > 35 and m["iou"]["1"]["iou"] > 0.95, m


def test_compare_exit_code_follows_the_thresholds(sphere_bin, manifest, tmp_path):
    entry = manifest["scenes"]["sphere"]
    size = (entry["width"], entry["height"])
    ref = references.REFERENCES / "sphere.exr"
    good, bad = tmp_path / "good.exr", tmp_path / "bad.exr"
    ours.render(references.SCENES / "sphere.json", good, size=size, spp=entry["spp"], shadows="hard")
    ours.render(references.SCENES / "sphere.json", bad, size=size, spp=entry["spp"], shadows="none")
    assert cli.main(["compare", str(good), str(ref), "--out", str(tmp_path / "g")]) == 0
    assert cli.main(["compare", str(bad), str(ref), "--out", str(tmp_path / "b")]) == 1
    # One report folder, two runs: the failing run without --html leaves no index.html of the passing one.
    shared = tmp_path / "shared"
    assert cli.main(["compare", str(good), str(ref), "--out", str(shared), "--html"]) == 0
    assert cli.main(["compare", str(bad), str(ref), "--out", str(shared)]) == 1
    assert not (shared / "index.html").exists()
    assert json.loads((shared / "metrics.json").read_text())["psnr"] < 40
