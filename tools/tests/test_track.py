"""Metrics over commits: the regression rule of `history`, and the committed metrics file."""

import json

import pytest

from sphere_tools import track


def _row(commit, psnr, frac=0.001, scene="sphere"):
    m = {name: 1.0 for name in track.TOLERANCE}
    m.update(psnr=psnr, interior_psnr=psnr, frac_gt1=frac, frac_gt8=frac, interior_frac_gt8=frac)
    return {"commit": commit, "scene": scene, "engine": "baseline", "precision": "f64", "metrics": m}


def test_regressions_beyond_the_tolerance_only():
    rows = [_row("a", 40.0), _row("b", 40.0 - track.TOLERANCE["psnr"] / 2)]
    assert track.regressions(rows) == []
    rows = [_row("a", 40.0), _row("b", 39.0)]
    problems = track.regressions(rows)
    assert len(problems) == 2 and "psnr 40 at a -> 39 at b" in problems[0]
    assert track.regressions([_row("a", 40.0), _row("b", 40.0, frac=0.01)])  # more pixels off
    assert track.regressions([_row("a", 40.0), _row("b", 45.0)]) == []  # better is fine
    assert track.regressions([_row("a", 40.0)]) == []  # nothing to compare


def test_history_exit_code_and_plot(tmp_path):
    f = tmp_path / "m.jsonl"
    f.write_text("".join(json.dumps(r) + "\n" for r in [_row("a", 40.0), _row("b", 30.0)]))
    assert track.history(f, tmp_path / "h.png", log=print) == 1
    assert (tmp_path / "h.png").stat().st_size > 0
    f.write_text("".join(json.dumps(r) + "\n" for r in [_row("a", 40.0), _row("b", 41.0)]))
    assert track.history(f, tmp_path / "h.png", log=print) == 0


def test_committed_metrics_have_rows_for_every_reference(manifest):
    rows = [json.loads(line) for line in track.METRICS_FILE.read_text().splitlines() if line.strip()]
    assert rows, "reference/metrics.jsonl is empty: run tools/sphere-tools track"
    scenes = {r["scene"] for r in rows if r["engine"] == "baseline" and r["precision"] == "f64"}
    assert set(manifest["scenes"]) <= scenes
    for r in rows:
        assert {"date", "commit", "render_seconds", "metrics", "width", "height", "spp"} <= set(r)


def test_track_in_the_process_and_through_the_binary_record_the_same_metrics(sphere_bin, tmp_path):
    import sphere

    from sphere_tools import ours

    module = ours.Module(sphere)
    commit = ours.git_sha()
    if not commit.startswith(module.revision.removeprefix("g").removesuffix(".dirty")):
        pytest.skip(f"the installed module ({module.revision}) is not built from this checkout ({commit[:12]})")
    kinds = {"scenes": ["sphere", "plane"], "engines": ["simd"], "precisions": ["f32"], "log": lambda _: None}
    a = track.track(**kinds, metrics_file=tmp_path / "a.jsonl", renderer=module)
    b = track.track(**kinds, metrics_file=tmp_path / "b.jsonl", renderer=ours.Binary(sphere_bin))
    assert [r["renderer"] for r in a + b] == ["module"] * 2 + ["binary"] * 2
    assert [r["metrics"] for r in a] == [r["metrics"] for r in b]
    assert [json.loads(line) for line in (tmp_path / "a.jsonl").read_text().splitlines()] == a


def test_track_refuses_a_module_built_from_another_commit(tmp_path):
    import sphere

    from sphere_tools import ours

    module = ours.Module(sphere)
    module.revision = "g0123456789ab"
    with pytest.raises(RuntimeError, match="built from g0123456789ab, but this checkout is at"):
        track.track(scenes=["sphere"], metrics_file=tmp_path / "m.jsonl", renderer=module)
    assert not (tmp_path / "m.jsonl").exists()
