"""Metrics over commits: the regression rule of `history`, and the committed metrics file."""

import json

import pytest

from sphere_tools import history, track


def _row(commit, psnr, frac=0.001, scene="sphere", **extra):
    m = dict.fromkeys(history.TOLERANCE, 1.0)
    m.update(psnr=psnr, interior_psnr=psnr, frac_gt1=frac, frac_gt8=frac, interior_frac_gt8=frac)
    return {"commit": commit, "scene": scene, "engine": "simd", "precision": "f64", "metrics": m, **extra}


def _problems(rows, order, baseline=None):
    return [(p.kind, p.metric, p.commit) for p in history.problems(history.build(rows, order), baseline)]


def test_steps_beyond_the_tolerance_only():
    tol = history.TOLERANCE["psnr"]
    assert _problems([_row("a", 40.0), _row("b", 40.0 - tol / 2)], ["a", "b"]) == []
    assert ("step", "psnr", "b") in _problems([_row("a", 40.0), _row("b", 39.0)], ["a", "b"])
    assert ("step", "frac_gt1", "b") in _problems([_row("a", 40.0), _row("b", 40.0, frac=0.01)], ["a", "b"])
    assert _problems([_row("a", 40.0), _row("b", 45.0)], ["a", "b"]) == []  # better is fine
    assert _problems([_row("a", 40.0)], ["a"]) == []  # nothing to compare


def test_history_follows_git_order_not_the_order_of_the_file():
    """A backfilled old commit appended last takes its place in the past: the real newest stays the newest."""
    rows = [_row("b", 40.0), _row("c", 40.0), _row("a", 30.0)]  # a recorded last, but oldest
    h = history.build(rows, ["a", "b", "c"])
    assert h.commits == ["a", "b", "c"]
    assert _problems(rows, ["a", "b", "c"]) == []  # 30 -> 40 is an improvement
    rows.append(_row("z", 10.0))  # not an ancestor of HEAD
    rows.append(_row("c", 10.0, dirty=True))  # a dirty tree
    rows.append({"commit": "c", "scene": "sphere", "engine": "simd", "precision": "f64", "note": "no --precision"})
    h = history.build(rows, ["a", "b", "c"])
    assert h.commits == ["a", "b", "c"] and h.series[("sphere", "simd", "f64")]["c"]["psnr"] == 40.0
    assert h.set_aside == {"not an ancestor of HEAD": 1, "dirty tree": 1, "no metrics": 1}


def test_drift_fires_where_no_single_step_does():
    tol = history.TOLERANCE["psnr"]
    order = list("abcdef")
    rows = [_row(c, 40.0 - i * 0.6 * tol) for i, c in enumerate(order)]  # 0.15 dB a commit
    found = _problems(rows, order)
    assert ("drift", "psnr", "f") in found and not [p for p in found if p[0] == "step"]
    # From a later baseline the loss is within tolerance.
    assert _problems(rows, order, baseline="e") == []


def test_first_moved_names_the_commit_and_both_values():
    order = list("abcde")
    rows = [_row("a", 40.0), _row("b", 40.1), _row("c", 40.2), _row("d", 38.0), _row("e", 38.0)]
    h = history.build(rows, order)
    found = history.first_moved(h, ("sphere", "simd", "f64"), "psnr")
    assert found == {"since": "a", "value_since": 40.0, "before": "c", "commit": "d", "value": 38.0}
    assert history.first_moved(h, ("sphere", "simd", "f64"), "psnr", since="d") is None


def test_history_exit_code_and_plot(tmp_path):
    order = ["a", "b", "c"]
    torus = [_row(c, 40.0, scene="torus") for c in order]
    lines = []
    bad = [_row("a", 40.0), _row("b", 30.0), _row("c", 30.0), *torus]
    # A step in the past is listed but does not fail: the newest commit is as good as the one before it...
    assert history.report(bad, tmp_path / "h.png", log=lines.append, order=order) == 1  # ...but it drifted
    assert any(line.startswith("past step sphere/simd/f64 psnr") for line in lines), lines
    assert any(line.startswith("REGRESSION drift sphere/simd/f64 psnr") for line in lines), lines
    assert (tmp_path / "h.png").read_bytes().startswith(b"\x89PNG")
    assert history.report(bad, None, baseline="b", log=lines.append, order=order) == 0
    assert history.report([_row("a", 40.0), _row("b", 41.0), *torus], None, log=lines.append, order=order) == 0


def test_gate_fails_when_head_is_worse_than_the_newest_record(sphere_bin):
    """The gate renders with the renderer it is given; records that claim a far better figure than the render
    reaches make it fail, naming the figure and the commit, and records equal to a render of this build pass."""
    from sphere_tools import ours

    renderer = ours.Binary(sphere_bin)
    order = history.git_order()
    head = order[-1]
    rows = track.track(
        scenes=["sphere"],
        engines=["simd"],
        precisions=["f64"],
        log=lambda _: None,
        metrics_file=None,
        renderer=renderer,
        commit=head,
    )
    lines = []
    assert history.gate(renderer, rows, scenes=["sphere"], engine="simd", log=lines.append) == 0, lines
    better = json.loads(json.dumps(rows))
    better[0]["metrics"]["psnr"] += 1.0
    lines = []
    assert history.gate(renderer, better, scenes=["sphere"], engine="simd", log=lines.append) == 1
    assert any("sphere/simd/f64 psnr" in line and f"at {head[:10]} (recorded)" in line for line in lines), lines


def test_committed_metrics_have_rows_for_every_reference(manifest):
    rows = [json.loads(line) for line in track.METRICS_FILE.read_text().splitlines() if line.strip()]
    assert rows, "reference/metrics.jsonl is empty: run tools/sphere-tools track"
    scenes = {r["scene"] for r in rows if r["engine"] == "baseline" and r["precision"] == "f64"}
    assert set(manifest["scenes"]) <= scenes
    for r in rows:
        # A render an older build could not make, or a commit that does not build, is recorded with a note
        # instead of metrics.
        if "metrics" in r:
            assert {"date", "commit", "width", "height", "spp", "render_seconds"} <= set(r), r
        else:
            assert r.get("commit") and r.get("note"), r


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


def test_history_baseline_takes_a_short_hash_and_refuses_what_it_cannot_use(tmp_path, capsys):
    """`--baseline` (history, dashboard) and `--since` (moved) take any revision git knows, as a short hash: a
    short hash used to match no row and be ignored without a word, the drift then measured from the first commit.
    A revision that is no commit, or a commit without rows, is a usage error (exit 2) naming the option."""
    from sphere_tools import backfill, cli, errors

    first, second = backfill.git("rev-list", "--max-count=2", "HEAD").split()[::-1]
    metrics = tmp_path / "m.jsonl"
    track.append_rows(metrics, [_row(first, 40.0), _row(second, 30.0)])
    # Drift from the first commit: exit 1; from the second, by its short hash: nothing to report.
    assert cli.main(["history", "--metrics", str(metrics)]) == 1
    assert cli.main(["history", "--metrics", str(metrics), "--baseline", second[:7]]) == 0
    capsys.readouterr()
    assert cli.main(["history", "--metrics", str(metrics), "--baseline", "no-such-revision"]) == errors.BAD_INPUT
    assert "--baseline no-such-revision: not a commit" in capsys.readouterr().err
    unrecorded = backfill.git("rev-parse", "HEAD~2").strip()
    assert (
        cli.main(["moved", "--metrics", str(metrics), "--scene", "sphere", "--since", unrecorded]) == errors.BAD_INPUT
    )
    assert f"--since {unrecorded}: commit {unrecorded[:10]} has no recorded rows" in capsys.readouterr().err
