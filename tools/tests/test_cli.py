"""The `sphere-tools` verbs as a newcomer runs them: reference, then compare --html, with exit codes."""

import json

from sphere_tools import cli, exr, ours, provenance, references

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


def test_compare_says_which_settings_differ_from_the_reference(sphere_bin, manifest, tmp_path, capsys):
    """The issue's two cases: the scene's default soft shadows against its hard-shadow reference, and spp 1
    against the spp-3 reference. `compare` names what differs before any figure; a render made alike says
    nothing of the kind. The committed reference (no header yet) is described by its manifest entry."""
    name = "soft_shadows"
    entry = manifest["scenes"][name]
    size = (entry["width"], entry["height"])
    scene = references.SCENES / f"{name}.json"
    alike, soft, one = tmp_path / "alike.exr", tmp_path / "soft.exr", tmp_path / "one.exr"
    ours.render(scene, alike, size=size, spp=entry["spp"], shadows=entry["shadows"])
    ours.render(scene, soft, size=size, spp=entry["spp"])
    ours.render(scene, one, size=size, spp=1, shadows=entry["shadows"])
    ref = references.REFERENCES / f"{name}.exr"
    made = provenance.read(alike)
    assert made["shadows"] == "hard" and made["spp"] == str(entry["spp"]) and made["engine"] == "baseline"
    assert made["scene_sha256"] == references.sha256(scene)

    def compare(image):
        code = cli.main(["compare", str(image), str(ref), "--html", "--out", str(tmp_path / image.stem)])
        out = capsys.readouterr().out
        return code, out, json.loads((tmp_path / image.stem / "metrics.json").read_text())

    code, out, m = compare(alike)
    assert code == 0 and "not rendered alike" not in out and m["settings_differ"] == [], out
    code, out, m = compare(soft)
    first = out.splitlines()[0]
    assert first.startswith("note: not rendered alike") and "shadows: soft here, hard in the reference" in first
    assert code == 1 and m["settings_differ"] == ["shadows: soft here, hard in the reference"], out
    page = (tmp_path / "soft" / "index.html").read_text()
    assert "Not rendered alike" in page and "shadows: soft here, hard in the reference" in page
    assert "Not rendered alike" not in (tmp_path / "alike" / "index.html").read_text()
    code, out, m = compare(one)
    assert f"spp: 1 here, {entry['spp']} in the reference" in out.splitlines()[0], out
    # A reference written now carries its header: compare reads it instead of the manifest.
    fresh = tmp_path / "fresh.ref.exr"
    assert cli.main(["reference", str(scene), "--size", "32x18", "--spp", "1", "-o", str(fresh)]) == 0
    header = provenance.read(fresh)
    assert header["renderer"] == "sphere-reference" and header["shadows"] == "hard" and header["spp"] == "1"
    assert header["scene_sha256"] == references.sha256(scene)
    small = tmp_path / "small.exr"
    ours.render(scene, small, size=(32, 18), spp=1, shadows="hard", precision="f32")
    capsys.readouterr()
    cli.main(["compare", str(small), str(fresh), "--out", str(tmp_path / "s")])
    assert "not rendered alike" not in capsys.readouterr().out


def test_differences_compare_values_not_spellings():
    ours_made = {"renderer": "sphere 0.1.0", "scene": "a.json", "spp": "3", "background": "[0.0,0.0,0.0]"}
    ref_made = {"renderer": "sphere-reference", "scene": "scenes/a.json", "spp": "3", "background": "[0, 0, 0]"}
    assert provenance.differences(ours_made, ref_made) == []
    assert provenance.differences(dict(ours_made, spp="2", precision="f32"), ref_made) == [
        "spp: 2 here, 3 in the reference"
    ]
