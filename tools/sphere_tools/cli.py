"""`tools/sphere-tools VERB ...`: one entry point for the reference renderer and the checks around it."""

import argparse
import json
import subprocess
import sys
import traceback
from pathlib import Path

from sphere_tools import errors, provenance
from sphere_tools.errors import UserError
from sphere_tools.ours import REPO

REPORTS = REPO / "target" / "reference-report"
# What `compare` writes into a report folder.
REPORT_FILES = ["metrics.json", "index.html", "ours.png", "reference.png", "diff.png", "flip.png", "band.png"]


def parse_size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    try:
        size = int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x180, got {text!r}") from None
    if min(size) < 1:
        raise argparse.ArgumentTypeError(f"sizes must be positive, got {text!r}")
    return size


def cmd_reference(args) -> int:
    from sphere_tools import references

    if args.all:
        if args.scene or args.output:
            raise UserError("--all takes no SCENE or -o: it writes reference/NAME.exr for every scenes/NAME.json")
        unknown = sorted(set(args.only or []) - set(references.scene_names()))
        if unknown:
            raise UserError(f"--only: no such scene in scenes/: {', '.join(unknown)}")
        references.regenerate(
            args.only,
            size=args.size or references.SIZE,
            spp=args.spp or references.SPP,
            workers=args.workers,
            scheduler=args.scheduler,
        )
        print(f"wrote {references.MANIFEST.relative_to(REPO)}")
        return 0
    if not args.scene:
        raise UserError("give a SCENE (or --all)")
    scene = errors.input_file(args.scene, "scene")
    out = errors.output_path(args.output or f"{scene.stem}.ref.exr", "-o", (".exr",))
    entry = references.render_to(
        scene, out, args.size, args.spp, args.shadows, args.max_depth, args.rotation_convention, args.segments
    )
    if entry["soft_shadows_replaced"]:
        print("note: soft shadows have no ray-traced equivalent; rendered hard shadows (compare with --shadows hard)")
    print(f"wrote {out} ({entry['width']}x{entry['height']}, spp {entry['spp']}, {entry['seconds']:.2f} s)")
    return 0


def cmd_compare(args) -> int:
    from sphere_tools import metrics, thresholds

    ours, ref = errors.input_file(args.ours, "image"), errors.input_file(args.ref, "reference")
    out_dir = errors.output_folder(args.out if args.out else REPORTS / ours.stem, "--out")
    m, maps = metrics.compare_files(ours, ref, args.exposure)
    # How each was made (their EXR headers; a committed reference without one, by its manifest entry), said
    # before any figure: a render with other settings than the reference's fails for that reason.
    differ = provenance.differences(provenance.read(ours), reference_made(ref))
    # A report folder holds one run: the files an earlier compare wrote there go first (an index.html of an
    # earlier run would otherwise stand above this run's figures when this one has no --html).
    for name in REPORT_FILES:
        (out_dir / name).unlink(missing_ok=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = args.scene or (ref.stem if ref.resolve().parent == (REPO / "reference") else None)
    failures = thresholds.check(scene, m) if scene in thresholds.THRESHOLDS else None
    m_out = dict(m, ours=str(ours), reference=str(ref), thresholds_scene=scene if failures is not None else None)
    m_out["settings_differ"] = differ
    metrics.dump(m_out, out_dir / "metrics.json")
    images = metrics.write_maps(maps, out_dir)
    if args.html:
        title = f"{ours.name} vs {ref.name}"
        metrics.write_html(out_dir / "index.html", m, images, title, failures, differ)
    if differ:
        print("note: not rendered alike, so the figures compare different renders: " + "; ".join(differ))
    print(summary(m))
    print(
        f"wrote {out_dir / 'metrics.json'}, {images['diff']}, {images['flip']}" + (", index.html" if args.html else "")
    )
    if failures is not None:
        if failures:
            print(f"FAILS the thresholds of {scene}:")
            for line in failures:
                print(f"  {line}")
            return 1
        print(f"within the thresholds of {scene}")
    return 0


def reference_made(ref: Path) -> dict:
    """How the reference image `ref` was made: its header, or for reference/NAME.exr written before headers
    were, its manifest entry."""
    from sphere_tools import references

    made = provenance.read(ref)
    if made or ref.resolve().parent != references.REFERENCES.resolve():
        return made
    entry = references.load_manifest()["scenes"].get(ref.stem)
    return provenance.of_reference(entry, references.scene_settings(entry)) if entry else {}


def summary(m: dict) -> str:
    return (
        f"PSNR {m['psnr']:.2f} dB  SSIM {m['ssim']:.4f}  FLIP {m['flip']:.4f}  "
        f">1/255 {m['frac_gt1']:.4%}  >8/255 {m['frac_gt8']:.4%}  IoU min {m['iou_min']:.4f}\n"
        f"edge band {m['edge_band_fraction']:.2%} of pixels: interior PSNR {m['interior_psnr']:.2f} dB, "
        f">8/255 {m['interior_frac_gt8']:.4%}; band PSNR {m['band_psnr']:.2f} dB, >8/255 {m['band_frac_gt8']:.2%}"
    )


def cmd_measure(args) -> int:
    """Our baseline f64 render of each scene against its reference, printed as MEASURED entries."""
    from sphere_tools import exr, metrics, ours, references, thresholds

    manifest = references.load_manifest()
    names = args.scenes or sorted(manifest["scenes"])
    keys = list(next(iter(thresholds.MEASURED.values())))
    renderer = ours.backend()
    for name in names:
        r = references.render_like(renderer, name, "baseline", "f64", manifest)
        m, _ = metrics.compare_channels(r.channels, exr.read(references.REFERENCES / f"{name}.exr"))
        figures = ", ".join(f'"{k}": {float(f"{m[k]:.5g}")!r}' for k in keys)
        print(f'    "{name}": {{{figures}}},')
    return 0


def cmd_sdfcheck(args) -> int:
    from sphere_tools import sdfcheck

    unknown = sorted(set(args.kinds or []) - set(sdfcheck.CONFIGS))
    if unknown:
        raise UserError(f"--kinds: no such kind: {', '.join(unknown)} (known: {', '.join(sdfcheck.CONFIGS)})")
    if args.json:
        errors.output_path(args.json, "--json", (".json",))
    report = sdfcheck.run(
        kinds=args.kinds, segments=args.segments, points=args.points, seed=args.seed, backend=args.backend, log=print
    )
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    failed = [k for k, r in report.items() if not r["ok"]]
    print("sdfcheck: " + ("all kinds pass" if not failed else "FAILED: " + ", ".join(failed)))
    return 1 if failed else 0


def cmd_track(args) -> int:
    from sphere_tools import track

    track.track(
        scenes=args.scenes, engines=args.engines, precisions=args.precisions, log=print, time_runs=args.time_runs
    )
    return 0


def cmd_sweep(args) -> int:
    from sphere_tools import sweep

    csv_path = errors.output_path(args.output, "-o", (".csv",))
    if args.plot:
        errors.output_path(args.plot, "--plot", (".png",))
    parts = csv_path.with_suffix(".parts.jsonl")
    if args.fresh:
        parts.unlink(missing_ok=True)
    if args.from_csv:
        rows = sweep.read_csv(errors.input_file(args.from_csv, "--from-csv"))
    else:
        rows = sweep.sweep(
            scenes=args.scenes,
            engines=args.engines,
            cullings=args.cullings,
            precisions=args.precisions,
            steppings=args.steppings,
            epsilons=args.epsilons,
            max_steps=args.max_steps,
            spps=args.spp,
            reps=args.reps,
            threads=args.threads,
            log=print,
            workers=args.workers,
            scheduler=args.scheduler,
            parts=parts,
        )
    # Judged here, for a fresh sweep and a CSV read back alike.
    noise, where = sweep.noise_band(rows)
    sweep.pareto(rows, noise)
    sweep.write_csv(rows, csv_path)
    print(f"wrote {csv_path} ({len(rows)} configurations)")
    if args.plot:
        sweep.plot(rows, Path(args.plot))
        print(f"wrote {args.plot}")
    print(f"timing noise {noise:.1%} ({where})")
    lines = sweep.summary(rows, noise)
    for line in lines + sweep.equal_error_speedups(rows):
        print(line)
    return errors.OK if all("NOT on the" not in line for line in lines) else errors.CHECKS_FAILED


def _rows(path) -> list[dict]:
    from sphere_tools import track

    return track.read_rows(errors.input_file(path, "metrics file"))


def _commit(rev: str | None, option: str, rows: list[dict]) -> str | None:
    """The full hash of `rev` (a short hash, a tag, HEAD~3), which must be a recorded commit: a revision that
    matched no row used to be ignored without a word, and the series then started at their first commit."""
    if rev is None:
        return None
    from sphere_tools import backfill

    try:
        full = backfill.git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}").strip()
    except subprocess.CalledProcessError:
        raise UserError(f"{option} {rev}: not a commit of this repository") from None
    if not any(r.get("commit") == full for r in rows):
        raise UserError(
            f"{option} {rev}: commit {full[:10]} has no recorded rows (backfill it, or choose one that has)"
        )
    return full


def cmd_history(args) -> int:
    from sphere_tools import history

    if args.plot:
        errors.output_path(args.plot, "--plot", (".png",))
    rows = _rows(args.metrics)
    return history.report(rows, args.plot or None, _commit(args.baseline, "--baseline", rows), log=print)


def cmd_dashboard(args) -> int:
    from sphere_tools import dashboard

    out = errors.output_folder(args.output, "-o")
    rows = _rows(args.metrics)
    index = dashboard.write(rows, out, _commit(args.baseline, "--baseline", rows))
    print(f"wrote {index} (serve it: python3 -m http.server -d {index.parent} -b 127.0.0.1)")
    return 0


def cmd_backfill(args) -> int:
    from sphere_tools import backfill

    engines = args.engines if args.engines not in (["default"], ["all"]) else args.engines[0]
    if not args.build_timeout >= 0:
        raise UserError(f"--build-timeout {args.build_timeout}: give minutes >= 0 (0: no limit)")
    s = backfill.backfill(
        args.range,
        engines,
        args.precisions,
        args.scenes,
        args.limit,
        log=print,
        time_runs=args.time_runs,
        workers=args.workers,
        scheduler=args.scheduler,
        newest_first=not args.oldest_first,
        build_timeout=args.build_timeout * 60 if args.build_timeout > 0 else None,
    )
    print(
        f"backfill: {s['recorded']} commits recorded (build {s['build_seconds']:.0f} s, renders "
        f"{s['render_seconds']:.0f} s)" + (f"; {len(s['failed'])} did not build" if s["failed"] else "")
    )
    return 1 if s["failed"] else 0


def cmd_moved(args) -> int:
    from sphere_tools import backfill, history

    rows = _rows(args.metrics)
    h = history.build(rows)
    k = (args.scene, args.engine, args.precision)
    if k not in h.series:
        known = ", ".join(sorted({"/".join(x) for x in h.series})) or "none"
        raise UserError(f"no recorded series {'/'.join(k)} (known: {known})")
    found = history.first_moved(h, k, args.metric, _commit(args.since, "--since", rows))
    tol = history.TOLERANCE[args.metric]
    if found is None:
        print(f"{'/'.join(k)} {args.metric}: within {tol} of its first recorded value on every recorded commit")
        return 0
    print(
        f"{'/'.join(k)} {args.metric} moved beyond {tol} at {found['commit'][:10]}: {found['value_since']:.6g} at "
        f"{found['since'][:10]} -> {found['value']:.6g}"
    )
    gap = history.unrecorded_between(found["before"], found["commit"], backfill.candidates())
    if gap:
        print(
            f"  {len(gap)} pixel-moving commits between {found['before'][:10]} and {found['commit'][:10]} are not "
            f"recorded, so the move may be in one of them: tools/sphere-tools backfill {found['before'][:10]}.."
            f"{found['commit'][:10]}"
        )
    else:
        print(f"  the commit before it on record, {found['before'][:10]}, is its parent among pixel-moving commits")
    return 0


def cmd_gate(args) -> int:
    from sphere_tools import history, ours

    rows = _rows(args.metrics)
    return history.gate(ours.backend(), rows, args.scenes, args.engine, args.precision)


def cmd_heatmap(args) -> int:
    from . import heatmap

    out = errors.output_path(
        args.output or str(Path(args.exr).with_suffix("")) + f".{args.channel}.png", "-o", (".png",)
    )
    values = heatmap.layer(errors.input_file(args.exr, "image"), args.channel)
    s = heatmap.summary(values)
    heatmap.draw(values, out, f"{Path(args.exr).name}: {args.channel} (total {s['total']:.0f}, max {s['max']:.0f})")
    print(f"{args.channel}: {s['nonzero']} of {s['pixels']} pixels nonzero, total {s['total']:.0f}, max {s['max']:.0f}")
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sphere-tools",
        description="Independent checks of sphere: reference renders (Mitsuba/Dr.Jit), image metrics, SDF checks "
        "against manifold3d meshes, metrics over commits. See docs/reference.md.",
    )
    sub = p.add_subparsers(dest="verb", required=True)

    r = sub.add_parser("reference", help="render the Mitsuba/Dr.Jit reference of a scene (EXR)")
    r.description = (
        "Render the reference image of a scene: linear R, G, B plus depth, normal and object_id layers, as "
        "`sphere render` writes them. Soft shadows are rendered hard (no ray-traced equivalent)."
    )
    r.add_argument("scene", nargs="?", help="scene JSON")
    r.add_argument("-o", "--output", help="output EXR (default SCENE.ref.exr)")
    r.add_argument("--all", action="store_true", help="regenerate reference/NAME.exr for every scenes/*.json")
    r.add_argument("--only", nargs="+", metavar="NAME", help="with --all: only these scenes (e.g. a new one)")
    r.add_argument("--workers", type=int, help="with --all: one task per scene on a local Dask cluster of N processes")
    r.add_argument("--scheduler", help="with --all: ... or on the Dask cluster at this address")
    r.add_argument("--size", type=parse_size, metavar="WxH", help="image size (default: the scene's; --all: 320x180)")
    r.add_argument("--spp", type=int, metavar="N", help="N×N samples per pixel (default: the scene's; --all: 3)")
    r.add_argument("--shadows", choices=["none", "hard"], help="shadows (default: the scene's, soft → hard)")
    r.add_argument("--max-depth", type=int, metavar="N", help="reflection depth (default: the scene's)")
    r.add_argument("--rotation-convention", choices=["course", "sphere"], help="default: the scene's")
    r.add_argument("--segments", type=int, metavar="N", help="circular segments of curved meshes (default 256)")
    r.set_defaults(func=cmd_reference)

    c = sub.add_parser("compare", help="metrics, diff and FLIP maps of ours against a reference")
    c.description = (
        "Compare two EXR images (ours first): PSNR, SSIM, mean FLIP, per-object silhouette IoU, fractions of pixels "
        "off by more than 1/255 and 8/255, each also split into edge band and interior. Writes metrics.json, "
        "diff.png and flip.png (and index.html with --html) to --out. Against a committed reference/NAME.exr, "
        "checks the thresholds of NAME and exits 1 if they fail."
    )
    c.add_argument("ours", help="our EXR (sphere render -o X.exr)")
    c.add_argument("ref", help="reference EXR")
    c.add_argument("--out", help="output folder (default target/reference-report/OURS-STEM)")
    c.add_argument("--html", action="store_true", help="also write index.html: ours / reference / diff side by side")
    c.add_argument("--exposure", type=float, default=1.0, help="exposure before the tone map (default 1)")
    c.add_argument("--scene", help="scene name whose thresholds apply (default: the reference's file name)")
    c.set_defaults(func=cmd_compare)

    ms = sub.add_parser("measure", help="print our figures against the references, as thresholds.MEASURED entries")
    ms.description = (
        "Render every scene with a reference (baseline, f64, the reference's settings), compare, and print the "
        "figures in the form of MEASURED in thresholds.py: for a new scene or after a deliberate image change."
    )
    ms.add_argument("scenes", nargs="*", help="scene names (default: every scene with a reference)")
    ms.set_defaults(func=cmd_measure)

    s = sub.add_parser("sdfcheck", help="our SDFs against signed distances to manifold3d meshes")
    s.description = (
        "For each kind, at several sizes and rotations, sample points near the surface, inside, outside and far "
        "away; compare `sphere sdf` with the signed distance to the kind's manifold3d mesh (libigl, or trimesh with "
        "--backend trimesh). Reports sign "
        "agreement, max and 99th-percentile error relative to the mesh's tessellation bound, and the sphere-tracing "
        "bound |sdf| <= distance + tolerance (and >= for exact SDFs, outside). Exits 1 if a kind fails."
    )
    s.add_argument("--kinds", nargs="+", help="kinds to check (default: all but plane)")
    s.add_argument("--segments", type=int, default=128, help="circular segments of curved meshes (default 128)")
    s.add_argument("--points", type=int, default=400, help="points per class per configuration (default 400)")
    s.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    s.add_argument("--backend", choices=["igl", "trimesh"], default="igl", help="mesh distances (default igl)")
    s.add_argument("--json", help="also write the report as JSON")
    s.set_defaults(func=cmd_sdfcheck)

    t = sub.add_parser("track", help="render with every engine and precision, append metrics to metrics.jsonl")
    t.description = (
        "Render every scene with a committed reference with each engine and precision that `sphere` has, at the "
        "reference's size and samples, compare, and append one JSON line per (commit, scene, engine, precision) "
        "to reference/metrics.jsonl."
    )
    t.add_argument("--scenes", nargs="+", help="scene names (default: every scene with a reference)")
    t.add_argument("--engines", nargs="+", help="engines (default: every engine `sphere render --help` lists)")
    t.add_argument("--precisions", nargs="+", help="precisions (default: f64 f32)")
    t.add_argument("--time-runs", type=int, default=3, help="renders per row; times are their median (default 3)")
    t.set_defaults(func=cmd_track)

    sw = sub.add_parser("sweep", help="run time against error over a grid of settings, with the Pareto front")
    sw.description = (
        "Render scenes with a committed reference over every combination of the given engines, precisions, "
        "stepping modes, epsilons, step budgets and samples per pixel (at the reference's size), time each as the "
        "median of interleaved repetitions, score it against the reference (FLIP, PSNR, silhouette IoU), mark the "
        "Pareto front of time against FLIP, write a CSV and a plot. Exit 1 when a default configuration is not "
        "within the timing noise of the front (docs/precision.md)."
    )
    sw.add_argument(
        "--scenes", nargs="+", default=["showcase", "bench96"], help="scene names (default: showcase bench96)"
    )
    sw.add_argument("--engines", nargs="+", default=["simd"], help="engines (default: simd)")
    sw.add_argument(
        "--from-csv",
        metavar="CSV",
        help="judge and plot the rows of an earlier sweep's CSV again instead of rendering (e.g. docs/sweep.csv)",
    )
    sw.add_argument(
        "--cullings", nargs="+", default=["bounded"], help="culling modes of the simd engine (default: bounded)"
    )
    sw.add_argument("--precisions", nargs="+", default=["f32", "f64"], help="precisions (default: f32 f64)")
    sw.add_argument(
        "--steppings",
        nargs="+",
        default=["floor", "relaxed", "plain", "naive", "min-step"],
        help="stepping modes (default: all five)",
    )
    sw.add_argument("--epsilons", nargs="+", type=float, help="hit epsilons (default: each scene's own)")
    sw.add_argument("--max-steps", nargs="+", type=int, help="step budgets (default: each scene's own)")
    sw.add_argument("--spp", nargs="+", type=int, help="samples per pixel per axis (default: the reference's)")
    sw.add_argument("--reps", type=int, default=3, help="interleaved repetitions per configuration (default 3)")
    sw.add_argument("--threads", type=int, help="render threads (default: all cores)")
    sw.add_argument("--workers", type=int, help="run the scenes' blocks on a local Dask cluster of N processes")
    sw.add_argument("--scheduler", help="run them on the Dask cluster at this address (tcp://HOST:PORT)")
    sw.add_argument(
        "--fresh", action="store_true", help="ignore finished blocks of an earlier run (OUTPUT.parts.jsonl)"
    )
    sw.add_argument("-o", "--output", default=str(REPORTS / "sweep.csv"), help="CSV (default target/reference-report)")
    sw.add_argument("--plot", default=str(REPORTS / "sweep.png"), help="plot PNG ('' for none)")
    sw.set_defaults(func=cmd_sweep)

    hm = sub.add_parser("heatmap", help="a heatmap PNG of one layer of our EXR (stalls, steps, depth)")
    hm.description = (
        "Draw one layer of an EXR written by `sphere render -o X.exr` as a heatmap with a colour bar: `stalls` "
        "(steps that did not move their ray, docs/precision.md), `steps`, `depth`, ... Prints the layer's total."
    )
    hm.add_argument("exr", help="EXR written by sphere render")
    hm.add_argument("--channel", default="stalls", help="layer to draw (default: stalls)")
    hm.add_argument("-o", "--output", help="output PNG (default EXR-STEM.CHANNEL.png)")
    hm.set_defaults(func=cmd_heatmap)

    metrics_file = str(REPO / "reference" / "metrics.jsonl")
    h = sub.add_parser("history", help="metrics over commits in git order; exit 1 on a regression at the newest")
    h.description = (
        "Read the recorded metrics in git order (HEAD's ancestors, oldest first), list every step (a commit worse "
        "than the one recorded before it) and drift (the newest worse than the best since the baseline) beyond "
        "the tolerances of history.py, plot PSNR per scene relative to the baseline, and exit 1 if the newest "
        "recorded commit has a step or drift."
    )
    h.add_argument("--metrics", default=metrics_file, help="JSON lines file (default reference/metrics.jsonl)")
    h.add_argument("--plot", default=str(REPORTS / "history.png"), help="output PNG ('' for none)")
    h.add_argument("--baseline", help="recorded commit to measure drift and plot changes from (default: first)")
    h.set_defaults(func=cmd_history)

    d = sub.add_parser("dashboard", help="the metrics history as a static HTML site")
    d.description = (
        "Write a static site of the history: one panel per scene and figure relative to --baseline, engines and "
        "precisions as lines, steps and drift marked, each point a link to its commit's page; render times too."
    )
    d.add_argument(
        "-o", "--output", default=str(REPORTS / "dashboard"), help="folder (default target/reference-report)"
    )
    d.add_argument("--baseline", help="recorded commit the changes are measured from (default: the first recorded)")
    d.add_argument("--metrics", default=metrics_file, help="JSON lines file")
    d.set_defaults(func=cmd_dashboard)

    b = sub.add_parser("backfill", help="build past commits and record their metrics")
    b.description = (
        "Build each pixel-moving commit (touching src/ or Cargo.*) of RANGE that has no clean rows yet, in one "
        "reused worktree under target/backfill with one shared cargo target directory, and record its renders "
        "of today's scenes against today's references. Resumes: recorded commits are skipped."
    )
    b.add_argument("range", nargs="?", help="git range such as A..B (default: from the reference tools to HEAD)")
    b.add_argument("--engines", nargs="+", default=["default"], help="'default' (each build's first), 'all', or names")
    b.add_argument("--precisions", nargs="+", help="precisions (default: f64)")
    b.add_argument("--scenes", nargs="+", help="scene names (default: every scene with a reference)")
    b.add_argument("--limit", type=int, help="record at most this many commits")
    b.add_argument("--time-runs", type=int, default=1, help="renders per row, times their median (default 1)")
    b.add_argument("--workers", type=int, help="build and record commits on a local Dask cluster of N processes")
    b.add_argument("--oldest-first", action="store_true", help="record the oldest commits first (default: newest)")
    b.add_argument(
        "--build-timeout",
        type=float,
        default=45,
        metavar="MINUTES",
        help="stop a commit's build after this long and record it as not built (default 45; 0: no limit)",
    )
    b.add_argument("--scheduler", help="... or on the Dask cluster at this address (tcp://HOST:PORT)")
    b.set_defaults(func=cmd_backfill)

    mv = sub.add_parser("moved", help="the first commit where a figure moved beyond its tolerance")
    mv.description = (
        "Name the first recorded commit (git order) whose figure differs from the one at --since (default: the "
        "first recorded) by more than its tolerance, with both values, and say whether unrecorded pixel-moving "
        "commits lie before it."
    )
    mv.add_argument("--scene", required=True)
    mv.add_argument("--engine", default="simd")
    mv.add_argument("--precision", default="f64")
    mv.add_argument("--metric", default="psnr", choices=sorted(history_tolerances()))
    mv.add_argument("--since", help="recorded commit to start from (default: the first recorded)")
    mv.add_argument("--metrics", default=metrics_file, help="JSON lines file")
    mv.set_defaults(func=cmd_moved)

    g = sub.add_parser("gate", help="HEAD's default renders against the newest recorded commit; exit 1 if worse")
    g.description = (
        "Render every scene with a reference at HEAD (the module in this process, or SPHERE_BIN) with the default "
        "engine in f64 and compare each figure with the newest recorded commit's; exit 1 with the figure, both "
        "values and that commit when HEAD is worse beyond the tolerance."
    )
    g.add_argument("--scenes", nargs="+", help="scene names (default: every scene with a reference)")
    g.add_argument("--engine", help="engine (default: the renderer's default)")
    g.add_argument("--precision", default="f64")
    g.add_argument("--metrics", default=metrics_file, help="JSON lines file")
    g.set_defaults(func=cmd_gate)
    return p


def history_tolerances() -> dict:
    from sphere_tools import history

    return history.TOLERANCE


def _user_errors() -> tuple:
    """UserError, and the Python API's SceneError (a scene the renderer refuses, with its JSON path)."""
    try:
        import sphere

        return UserError, sphere.SceneError
    except ImportError:
        return (UserError,)


def main(argv=None) -> int:
    """Runs one verb; exit codes as errors.py says: a user's mistake is one line on stderr and 2, a bug says
    "internal error" and shows its traceback, with 101."""
    args = build_parser().parse_args(argv)
    verb = f"sphere-tools {args.verb}"
    try:
        return args.func(args)
    except _user_errors() as e:
        print(f"{verb}: {e}", file=sys.stderr)
    except FileNotFoundError as e:
        print(f"{verb}: {e.filename}: no such file", file=sys.stderr)
    except (PermissionError, IsADirectoryError, NotADirectoryError) as e:
        print(f"{verb}: {e.filename}: {e.strerror}", file=sys.stderr)
    except KeyboardInterrupt:
        print(f"{verb}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 (anything else is a bug, not the user's doing)
        print(
            f"{verb}: internal error (a bug in sphere-tools; please report it with the traceback): {e}", file=sys.stderr
        )
        traceback.print_exc()
        return errors.INTERNAL
    return errors.BAD_INPUT
