#!/usr/bin/env python3
"""Plots of `sphere bench` results (the CSV of `sphere bench --csv FILE`).

    tools/.venv/bin/python tools/plot_bench.py sizes.csv objects.csv [--flops flops.csv] [--out DIR]

Writes into DIR (default: the current directory):

- time-vs-size.png: median render time (with its 95% interval) over the
  image size in megapixels, one panel per scene that was run at several
  sizes, one line per engine, precision and thread count;
- time-vs-objects.png: median render time over the number of objects in the
  scene, one panel per image size that was run on several scene sizes;
- roofline.png (only with --flops): the roofline of the SPHERE paper's
  figure 4c. Each engine, precision and thread count is a point at its
  operational intensity (flops per byte of compulsory memory traffic) and its
  GFlop/s, under the machine's roofs: the memory roof (copy bandwidth x
  intensity) and the compute roofs of one core, scalar, AVX2 and AVX-512 (f64
  solid, f32 dashed), and of all cores. A compute roof is cores x GHz x FMA
  units x lanes x 2 (an FMA is two flops); the lanes of a 256-bit register are
  4 f64 or 8 f32, of a 512-bit one 8 f64 or 16 f32. Compulsory traffic is what
  a render cannot avoid moving: the 8-bit RGB image it writes (3 bytes a
  pixel) and each object's data read once (21 numbers in the render's
  precision: a rotation and a position, up to 4 shape parameters, colour,
  reflection and shininess). The bandwidth is measured here (the best of 5
  copies of a 256 MiB array, counted as read + write, as STREAM counts) unless
  --bandwidth gives it;
- gflops-vs-threads.png (only with --flops): the same GFlop/s over the thread
  count, against the compute roofs.

The flop counts come from a CSV with the columns
scene,width,height,engine,precision,flops (the `flops` build, `tools/flops`),
and are matched to the timed rows on those five columns.

The clock defaults to the cpu_mhz column of the bench CSV (what /proc/cpuinfo
reported; pass --ghz for the real sustained clock) and the FMA units per core
to 2.
"""

import argparse
import csv
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

# Lanes per vector register by instruction set and precision.
LANES = {
    "scalar": {"f64": 1, "f32": 1},
    "SSE2": {"f64": 2, "f32": 4},
    "AVX2": {"f64": 4, "f32": 8},
    "AVX-512": {"f64": 8, "f32": 16},
}
ENGINE_ORDER = ["baseline", "algorithmic", "simd"]


def peak_gflops(cores, ghz, fma_units, lanes):
    """Peak GFlop/s: cores x GHz x FMA units x lanes x 2 flops per FMA."""
    return cores * ghz * fma_units * lanes * 2


def read_rows(paths):
    rows = []
    for path in paths:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                for key in ("objects", "width", "height", "threads", "reps"):
                    row[key] = int(row[key])
                for key in ("median_s", "ci_low_s", "ci_high_s"):
                    row[key] = float(row[key])
                rows.append(row)
    if not rows:
        raise SystemExit(f"error: no rows in {', '.join(map(str, paths))}")
    return rows


def series_key(row):
    # CSV files from before the culling column ran the default, exact.
    culling = row.get("culling") or ("exact" if row["engine"] == "simd" else "-")
    # And before the stepping column, the default stepping.
    stepping = row.get("stepping") or "floor"
    return (row["engine"], row["precision"], row["threads"], culling, stepping)


def series_sort(key):
    engine, precision, threads, culling, stepping = key
    rank = ENGINE_ORDER.index(engine) if engine in ENGINE_ORDER else len(ENGINE_ORDER)
    return (rank, engine, precision, threads, culling, stepping)


def label(key):
    engine, precision, threads, culling, stepping = key
    text = f"{engine} {precision} t{threads}" + ("" if culling == "-" else f" culling {culling}")
    return text + ("" if stepping == "floor" else f" stepping {stepping}")


def plot_series(ax, rows, x_of, tick_of):
    """One line per engine x precision x threads, with the 95% interval as
    error bars; ticks at the measured x values, labelled by tick_of(row)."""
    by_series = defaultdict(list)
    for row in rows:
        by_series[series_key(row)].append(row)
    for key in sorted(by_series, key=series_sort):
        pts = sorted(by_series[key], key=x_of)
        xs = [x_of(r) for r in pts]
        ys = [r["median_s"] for r in pts]
        err = [[r["median_s"] - r["ci_low_s"] for r in pts], [r["ci_high_s"] - r["median_s"] for r in pts]]
        style = {"off": ":", "bounded": "-."}.get(key[3], "-" if key[1] == "f64" else "--")
        marker = "o" if key[2] == 1 else "s"
        ax.errorbar(xs, ys, yerr=err, linestyle=style, marker=marker, markersize=4, capsize=2, label=label(key))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = {x_of(r): tick_of(r) for r in rows}
    ax.set_xticks(sorted(ticks), [ticks[x] for x in sorted(ticks)], fontsize=7)
    ax.minorticks_off()
    ax.set_ylabel("median time (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def panels(groups, title, xlabel, x_of, tick_of, out):
    """A figure with one panel per group (a list of (name, rows)); None if
    there is nothing to draw."""
    if not groups:
        return None
    fig, axes = plt.subplots(len(groups), 1, figsize=(7, 4 * len(groups)), squeeze=False)
    for ax, (name, rows) in zip(axes[:, 0], groups):
        plot_series(ax, rows, x_of, tick_of)
        ax.set_title(f"{title}: {name}")
        ax.set_xlabel(xlabel)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def time_vs_size(rows, out):
    by_scene = defaultdict(list)
    for row in rows:
        by_scene[row["scene"]].append(row)
    groups = [(s, rs) for s, rs in by_scene.items() if len({(r["width"], r["height"]) for r in rs}) > 1]
    pixels = lambda r: r["width"] * r["height"]
    size = lambda r: f"{r['width']}x{r['height']}"
    return panels(groups, "time over image size", "image size (pixels, log scale)", pixels, size, out)


def time_vs_objects(rows, out):
    """Generated scenes (named gen-...) only: a scene file is one point at its
    own object count and would join the generated series there."""
    by_size = defaultdict(list)
    for row in rows:
        if row["scene"].startswith("gen-"):
            by_size[f"{row['width']}x{row['height']}"].append(row)
    groups = [(s, rs) for s, rs in by_size.items() if len({r["objects"] for r in rs}) > 1]
    objects = lambda r: r["objects"]
    return panels(groups, "time over scene size", "objects in the scene", objects, lambda r: str(r["objects"]), out)


def read_flops(path):
    flops = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        need = {"scene", "width", "height", "engine", "precision", "flops"}
        missing = need - set(reader.fieldnames or [])
        if missing:
            raise SystemExit(f"error: {path}: missing columns {', '.join(sorted(missing))}")
        for row in reader:
            # A culling column (the bench CSV of the flops build has one) tells culling modes apart.
            key = (row["scene"], int(row["width"]), int(row["height"]), row["engine"], row["precision"])
            flops[key + (row.get("culling"),)] = float(row["flops"])
    return flops


def flops_of(flops, row):
    """The flop count of a timed row: of its culling mode where the flops file has one, else of its five
    columns."""
    key = (row["scene"], row["width"], row["height"], row["engine"], row["precision"])
    culling = row.get("culling")
    return flops.get(key + (culling,), flops.get(key + (None,)))


# Numbers of one object's data (see the module doc) and bytes of a number.
NUMBERS_PER_OBJECT = 21
NUMBER_BYTES = {"f64": 8, "f32": 4}
# The instruction set a row's engine ran, from the bench CSV's isa column.
# (The simd engine's portable path is written for 128-bit vectors.)
ISA_NAMES = {"avx512": "AVX-512", "avx2": "AVX2", "portable": "SSE2"}


def compulsory_bytes(row):
    """Bytes a render of `row` must move at least: the 8-bit RGB image it
    writes and each object's data read once."""
    number = NUMBER_BYTES.get(row["precision"], 8)
    return row["width"] * row["height"] * 3 + row["objects"] * NUMBERS_PER_OBJECT * number


def roofline_points(rows, flops):
    """(row, flops per compulsory byte, GFlop/s) for every timed row that
    has a flop count."""
    points = []
    for row in rows:
        n = flops_of(flops, row)
        if n is not None:
            points.append((row, n / compulsory_bytes(row), n / row["median_s"] / 1e9))
    return points


def measure_bandwidth(mib=256, reps=5):
    """Copy bandwidth in GB/s: the best of `reps` copies of a `mib` MiB
    array, counting each byte read and written (STREAM's copy)."""
    import numpy as np

    a = np.ones(mib * 2**20 // 8)
    b = np.empty_like(a)
    best = math.inf
    for _ in range(reps):
        start = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - start)
    return 2 * a.nbytes / best / 1e9


def row_lanes(row):
    """The instruction set and lanes a row's engine computed with: the
    scalar engines one lane, simd the lanes of the CSV's isa."""
    if row["engine"] != "simd":
        return "scalar", 1
    isa = ISA_NAMES.get(row.get("isa", ""), "scalar")
    return isa, LANES[isa][row["precision"]]


def machine_isas(rows):
    """The instruction sets of the machine the rows were timed on, up to
    the widest its CSV names (scalar always)."""
    order = list(LANES)
    widest = max((order.index(ISA_NAMES.get(r.get("isa", ""), "scalar")) for r in rows), default=0)
    return [isa for isa in order[: widest + 1] if isa != "SSE2" or widest == order.index("SSE2")]


def roof(intensity, bandwidth, peak):
    """Attainable GFlop/s at an operational intensity under one roof."""
    return min(peak, bandwidth * intensity)


def roofline(rows, flops, ghz, fma_units, cores, bandwidth, out):
    points = roofline_points(rows, flops)
    if not points:
        print("roofline: no bench row matches a row of the flops file (scene,width,height,engine,precision)")
        return None
    fig, ax = plt.subplots(figsize=(10, 5.5))
    precisions = {r["precision"] for r, _, _ in points}
    xs_max = max(i for _, i, _ in points) * 10
    xs = [10 ** (k / 20) for k in range(-40, int(20 * math.log10(xs_max)) + 1)]
    isas = machine_isas([r for r, _, _ in points])
    colours = {"SSE2": "tab:orange", "AVX2": "tab:blue", "AVX-512": "tab:red"}
    roofs = [("1 core scalar", 1, 1, "grey", "-")]
    for isa in isas[1:]:
        for precision, style in (("f64", "-"), ("f32", "--")):
            if precision in precisions:
                roofs.append((f"1 core {isa} {precision}", 1, LANES[isa][precision], colours[isa], style))
    if cores > 1:
        top = "f32" if "f32" in precisions else "f64"
        roofs.append((f"{cores} cores {isas[-1]} {top}", cores, LANES[isas[-1]][top], "black", "-."))
    highest = 0.0
    for name, n_cores, lanes, colour, style in roofs:
        peak = peak_gflops(n_cores, ghz, fma_units, lanes)
        highest = max(highest, peak)
        ys = [roof(x, bandwidth, peak) for x in xs]
        ax.plot(xs, ys, style, color=colour, linewidth=1, label=f"{name}: {peak:.0f} GFlop/s")
    xs = [x for x in xs if bandwidth * x <= 3 * highest]
    ax.plot(xs, [bandwidth * x for x in xs], ":", color="grey", linewidth=1, label=f"memory {bandwidth:.1f} GB/s")
    # simd with culling off evaluates every object at every step, as the paper's kernels do: a diamond.
    markers = {"baseline": "o", "algorithmic": "^", "simd": "s", "simd off": "D"}
    for row, intensity, gflops in sorted(points, key=lambda p: series_sort(series_key(p[0]))):
        name = label(series_key(row))
        marker = markers.get(f"{row['engine']} {row.get('culling')}", markers.get(row["engine"], "v"))
        filled = row["threads"] > 1
        colour = "tab:green" if row["precision"] == "f64" else "tab:purple"
        ax.plot(
            [intensity],
            [gflops],
            marker,
            markersize=7,
            color=colour,
            markerfacecolor=colour if filled else "white",
            label=name,
        )
        isa, lanes = row_lanes(row)
        attainable = roof(intensity, bandwidth, peak_gflops(row["threads"], ghz, fma_units, lanes))
        print(
            f"{row['scene']} {row['width']}x{row['height']} {name}: {intensity:.0f} flops/byte, {gflops:.2f} GFlop/s, {100 * gflops / attainable:.1f}% of its roof "
            f"({row['threads']} core(s) {isa})"
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("operational intensity (flops per byte of compulsory traffic)")
    ax.set_ylabel("GFlop/s")
    scenes = ", ".join(sorted({f"{r['scene']} {r['width']}x{r['height']}" for r, _, _ in points}))
    ax.set_title(f"roofline: {scenes} ({ghz:.2f} GHz, {fma_units} FMA units per core)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_ylim(top=3 * highest)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def gflops_vs_threads(rows, flops, ghz, fma_units, cores, out):
    points = [(row, gflops) for row, _, gflops in roofline_points(rows, flops)]
    if not points:
        print("gflops-vs-threads: no bench row matches a row of the flops file (scene,width,height,engine,precision)")
        return None
    fig, ax = plt.subplots(figsize=(7, 5))
    threads = list(range(1, max(cores, max(r["threads"] for r, _ in points)) + 1))
    colours = {"scalar": "grey", "SSE2": "tab:orange", "AVX2": "tab:blue", "AVX-512": "tab:red"}
    isas = machine_isas([r for r, _ in points])
    precisions = {r["precision"] for r, _ in points}
    for isa in isas:
        lanes = LANES[isa]
        for precision, style in (("f64", "-"), ("f32", "--")):
            if precision not in precisions or (isa == "scalar" and precision == "f32" and "f64" in precisions):
                continue  # the scalar peak is the same for both
            name = f"peak {isa}" if isa == "scalar" else f"peak {isa} {precision}"
            ys = [peak_gflops(t, ghz, fma_units, lanes[precision]) for t in threads]
            ax.plot(threads, ys, style, color=colours[isa], linewidth=1, label=name)
    by_series = defaultdict(list)
    for row, gflops in points:
        by_series[(row["engine"], row["precision"])].append((row["threads"], gflops, row))
    for engine, precision in sorted(by_series, key=lambda k: series_sort((k[0], k[1], 0, "", ""))):
        pts = sorted(by_series[(engine, precision)], key=lambda p: p[0])
        ax.plot(
            [p[0] for p in pts],
            [p[1] for p in pts],
            "o" if precision == "f64" else "s",
            markersize=6,
            label=f"{engine} {precision}",
        )
        for t, g, row in pts:
            share = g / peak_gflops(t, ghz, fma_units, LANES[isas[-1]][precision])
            print(
                f"{row['scene']} {row['width']}x{row['height']} {engine} {precision} t{t}: "
                f"{g:.2f} GFlop/s, {100 * share:.1f}% of the {isas[-1]} peak"
            )
    ax.set_yscale("log")
    ax.set_xticks(threads)
    ax.set_xlabel("threads")
    ax.set_ylabel("GFlop/s")
    ax.set_title(f"GFlop/s against peak ({ghz:.2f} GHz, {fma_units} FMA units per core)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description="Plot sphere bench results.")
    parser.add_argument("csv", nargs="+", type=Path, help="CSV files written by sphere bench --csv")
    parser.add_argument("--flops", type=Path, help="CSV with scene,width,height,engine,precision,flops")
    parser.add_argument("--out", type=Path, default=Path("."), help="directory for the PNG files")
    parser.add_argument("--ghz", type=float, help="clock for the peak lines (default: cpu_mhz of the CSV)")
    parser.add_argument("--fma-units", type=int, default=2, help="FMA units per core (default 2)")
    parser.add_argument("--cores", type=int, help="cores for the peak lines (default: cores of the CSV)")
    parser.add_argument("--bandwidth", type=float, help="memory roof in GB/s (default: measured with a copy)")
    args = parser.parse_args(argv)

    rows = read_rows(args.csv)
    args.out.mkdir(parents=True, exist_ok=True)
    written = [
        time_vs_size(rows, args.out / "time-vs-size.png"),
        time_vs_objects(rows, args.out / "time-vs-objects.png"),
    ]
    if args.flops is not None:
        ghz = args.ghz
        if ghz is None:
            mhz = [float(r["cpu_mhz"]) for r in rows if r.get("cpu_mhz")]
            if not mhz:
                parser.error("--ghz: the CSV has no cpu_mhz; give the clock")
            ghz = max(mhz) / 1000
        cores = args.cores or max(int(r.get("cores") or 1) for r in rows)
        if not (ghz > 0 and math.isfinite(ghz)):
            parser.error(f"--ghz: must be > 0, got {ghz}")
        flops = read_flops(args.flops)
        bandwidth = args.bandwidth
        if bandwidth is None:
            bandwidth = measure_bandwidth()
            print(f"memory bandwidth (copy, measured here): {bandwidth:.1f} GB/s")
        if not (bandwidth > 0 and math.isfinite(bandwidth)):
            parser.error(f"--bandwidth: must be > 0, got {bandwidth}")
        written.append(roofline(rows, flops, ghz, args.fma_units, cores, bandwidth, args.out / "roofline.png"))
        written.append(gflops_vs_threads(rows, flops, ghz, args.fma_units, cores, args.out / "gflops-vs-threads.png"))
    written = [w for w in written if w is not None]
    if not written:
        print("nothing to plot: no scene at several sizes, no size at several scene sizes, no --flops", file=sys.stderr)
    for w in written:
        print(f"wrote {w}")
    return written


if __name__ == "__main__":
    main()
