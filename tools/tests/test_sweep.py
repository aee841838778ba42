"""`sphere-tools sweep`: the Pareto marking on hand-made rows, and a small real sweep against a committed reference."""

import csv

from sphere_tools import cli, sweep


def row(seconds, flip, scene="s", default=False, stepping="floor", precision="f32"):
    c = sweep.Config(scene, "simd", "exact", precision, stepping, 1e-4, 1000, 1)
    return sweep.Row(c, seconds, 1, flip, 30.0, 1.0, 0.0, 0, 0, default=default)


def test_pareto_marks_the_front_and_the_noise_band():
    fast_bad, slow_good, dominated, close = row(1.0, 0.5), row(3.0, 0.1), row(3.5, 0.2), row(1.02, 0.6)
    other_scene = row(100.0, 1.0, scene="t")
    rows = [fast_bad, slow_good, dominated, close, other_scene]
    sweep.pareto(rows)
    assert [r.on_front for r in rows] == [True, True, False, False, True]
    # 1.02 s is within 5% of the 1.0 s front point, so within noise though dominated; 3.5 s is not.
    assert [r.near_front for r in rows] == [True, True, False, True, True]


def test_the_noise_band_is_the_spread_among_configurations_doing_the_same_work():
    plain, floor, relaxed = row(1.0, 0.1, stepping="plain"), row(1.04, 0.1), row(0.5, 0.2, stepping="relaxed")
    noise, where = sweep.noise_band([plain, floor, relaxed])
    assert abs(noise - 0.04) < 1e-12 and "1 groups" in where, (noise, where)
    # The median over groups: spreads 4%, 10% and 50% give 10%.
    others = [row(2.0, 0.3), row(2.2, 0.3, stepping="plain"), row(3.0, 0.4), row(4.5, 0.4, stepping="plain")]
    noise, where = sweep.noise_band([plain, floor, relaxed, *others])
    assert abs(noise - 0.10) < 1e-12 and "largest 50.0%" in where, (noise, where)
    # A different image (FLIP) or precision is different work: no group, the fixed band.
    assert sweep.noise_band([plain, relaxed, row(1.5, 0.1, precision="f64")])[0] == sweep.NOISE
    # A wider band keeps a point that a narrower one drops: 1.06 s against a 1.0 s front point at equal FLIP
    # (steps differ: other work).
    for noise, near in ((0.05, False), (0.08, True)):
        front, slower = row(1.0, 0.1), row(1.06, 0.1, stepping="plain")
        slower.steps = 7
        sweep.pareto([front, slower], noise)
        assert slower.near_front is near
    # The same work is never beaten, however far apart its times: they differ by noise alone.
    front, same = row(1.0, 0.1), row(1.5, 0.1, stepping="plain")
    sweep.pareto([front, same], 0.05)
    assert same.near_front


def test_the_f32_speed_up_is_taken_at_equal_error():
    f64 = row(2.0, 0.1, default=True, precision="f64")
    f32_default, f32_fine = row(1.0, 0.3, default=True), row(1.6, 0.09, stepping="plain")
    (line,) = sweep.equal_error_speedups([f64, f32_default, f32_fine, row(0.1, 0.5, stepping="naive")])
    assert "f32 default 2.00x faster" in line and "f32 is 1.25x faster (plain" in line, line
    (line,) = sweep.equal_error_speedups([f64, f32_default])
    assert "no f32 configuration is as close" in line, line


def test_summary_names_what_beats_a_default_off_the_front():
    best, default = row(1.0, 0.1, stepping="relaxed"), row(2.0, 0.2, default=True)
    rows = [best, default]
    sweep.pareto(rows)
    (line,) = sweep.summary(rows)
    assert "NOT on the f32 front" in line and "relaxed" in line, line


def test_a_default_is_judged_within_its_precision_and_told_when_the_other_beats_it():
    f64_default, f64_other = row(2.0, 0.1, default=True, precision="f64"), row(2.05, 0.1, precision="f64")
    f32_better = row(1.0, 0.05)
    rows = [f64_default, f64_other, f32_better]
    sweep.pareto(rows)
    assert not f64_default.on_front and f64_default.near_front
    (line,) = sweep.summary(rows)
    assert "within 5.0% of the f64 front" in line and "beaten in f32" in line, line


def test_a_small_sweep_of_the_sphere_scene(sphere_bin, tmp_path, capsys):
    out, plot = tmp_path / "sweep.csv", tmp_path / "sweep.png"
    args = ["sweep", "--scenes", "sphere", "--precisions", "f32", "f64", "--steppings", "floor", "naive"]
    args += ["--cullings", "exact", "bounded"]
    args += ["--epsilons", "1e-4", "1e-2", "--reps", "2", "-o", str(out), "--plot", str(plot)]
    code = cli.main(args)
    text = capsys.readouterr().out
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 * 2 * 2 * 2, text
    assert {r["stepping"] for r in rows} == {"floor", "naive"} and {r["culling"] for r in rows} == {"exact", "bounded"}
    assert all(float(r["seconds"]) > 0 and 0 <= float(r["flip"]) <= 1 and int(r["runs"]) == 2 for r in rows)
    # Each precision has exactly one default: bounded culling, floor stepping at the scene's own epsilon (1e-4).
    defaults = [r for r in rows if r["default"] == "True"]
    assert sorted(r["precision"] for r in defaults) == ["f32", "f64"]
    assert all(r["stepping"] == "floor" and r["culling"] == "bounded" and float(r["epsilon"]) == 1e-4 for r in defaults)
    # A coarse epsilon stops marches early, off the surface: it must score worse than the default.
    coarse = [r for r in rows if float(r["epsilon"]) == 1e-2 and r["stepping"] == "floor" and r["culling"] == "bounded"]
    for d in defaults:
        (c,) = [r for r in coarse if r["precision"] == d["precision"]]
        assert float(c["flip"]) > float(d["flip"]), (c, d)
    assert any(r["on_front"] == "True" for r in rows)
    assert plot.read_bytes().startswith(b"\x89PNG")
    # Judged again from its CSV, the sweep writes the same table and prints the same verdicts.
    code_again = cli.main(["sweep", "--from-csv", str(out), "-o", str(tmp_path / "again.csv"), "--plot", ""])
    text_again = capsys.readouterr().out
    assert list(csv.DictReader((tmp_path / "again.csv").open())) == rows
    verdicts = [line for line in text.splitlines() if " default " in line]
    assert verdicts == [line for line in text_again.splitlines() if " default " in line] and code_again == code
    assert code in (0, 1) and ("default f32" in text and "default f64" in text), text


def test_the_module_and_the_binary_sweep_alike(sphere_bin):
    """The sweep in this process (the `sphere` module) and through the binary: the same images, steps and stalls
    (so the same scores), each timed by the render's own wall time."""
    import sphere

    from sphere_tools import ours

    grid = {
        "scenes": ["sphere"],
        "engines": ["simd", "baseline"],
        "cullings": ["bounded"],
        "precisions": ["f32", "f64"],
    }
    grid.update(steppings=["floor"], epsilons=[1e-3], max_steps=None, spps=[1], reps=1, log=lambda _: None)
    by_module = sweep.sweep(**grid, renderer=ours.Module(sphere))
    by_binary = sweep.sweep(**grid, renderer=ours.Binary(sphere_bin))
    assert len(by_module) == len(by_binary) == 4
    for a, b in zip(by_module, by_binary):
        assert a.config == b.config
        assert (a.flip, a.psnr, a.iou_min, a.frac_gt1, a.steps, a.stalls) == (
            b.flip,
            b.psnr,
            b.iou_min,
            b.frac_gt1,
            b.steps,
            b.stalls,
        )
        assert a.steps > 0 and a.seconds > 0 and b.seconds > 0
