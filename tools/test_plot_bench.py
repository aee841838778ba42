"""Tests of tools/plot_bench.py on a small synthetic bench CSV (run by
tools/test as `python tools/test_plot_bench.py`; pytest collects it too)."""

import csv
import sys
import tempfile
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import plot_bench

COLUMNS = ["scene", "objects", "width", "height", "engine", "precision", "threads", "reps"]
COLUMNS += ["median_s", "ci_low_s", "ci_high_s", "cores", "cpu_mhz"]


def synthetic_rows():
    rows = []
    for engine, speed in (("baseline", 1.0), ("simd", 50.0)):
        for threads in (1, 2):
            # Image sizes on one scene: time proportional to pixels.
            for w, h in ((200, 100), (400, 200), (800, 400)):
                t = w * h * 1e-5 / speed / threads
                rows.append(["bench96", 96, w, h, engine, "f64", threads, 3, t, 0.9 * t, 1.2 * t, 2, 2600])
            # Scene sizes at one image size: time proportional to objects.
            for k in (6, 12, 24):
                t = k * 0.05 / speed / threads
                rows.append(
                    [f"gen-pk{k // 6}-s96", k, 1000, 500, engine, "f64", threads, 3, t, 0.9 * t, 1.1 * t, 2, 2600]
                )
    return rows


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


class PlotBench(unittest.TestCase):
    def test_peak_of_the_papers_laptop(self):
        # 6 cores, 2.6 GHz, 2 FMA units, 4 f64 lanes (AVX2): 249.6 GFlop/s,
        # of which the paper's 81 GFlop/s is 32.5%.
        self.assertAlmostEqual(plot_bench.peak_gflops(6, 2.6, 2, 4), 249.6)
        self.assertAlmostEqual(81 / plot_bench.peak_gflops(6, 2.6, 2, 4), 0.3245, places=3)

    def test_plots_from_a_synthetic_csv(self):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            write_csv(tmp / "bench.csv", COLUMNS, synthetic_rows())
            flops = [["bench96", 800, 400, e, "f64", f] for e, f in (("baseline", 4e9), ("simd", 3e9))]
            write_csv(tmp / "flops.csv", ["scene", "width", "height", "engine", "precision", "flops"], flops)
            args = [str(tmp / "bench.csv"), "--flops", str(tmp / "flops.csv"), "--bandwidth", "10", "--out", str(tmp)]
            written = plot_bench.main(args)
            names = sorted(p.name for p in written)
            expected = ["gflops-vs-threads.png", "roofline.png", "time-vs-objects.png", "time-vs-size.png"]
            self.assertEqual(names, expected)
            for p in written:
                self.assertTrue(p.read_bytes().startswith(b"\x89PNG"), p)

            rows = plot_bench.read_rows([tmp / "bench.csv"])
            points = plot_bench.roofline_points(rows, plot_bench.read_flops(tmp / "flops.csv"))
            # Two engines at two thread counts match the flop rows.
            self.assertEqual(len(points), 4)
            for row, intensity, gflops in points:
                flops = 4e9 if row["engine"] == "baseline" else 3e9
                self.assertAlmostEqual(gflops, flops / row["median_s"] / 1e9)
                # 800x400 RGB bytes and 96 objects of 21 f64 numbers.
                self.assertAlmostEqual(intensity, flops / (800 * 400 * 3 + 96 * 21 * 8))

    def test_compulsory_traffic_and_roofs(self):
        row = {"width": 10, "height": 10, "objects": 2, "precision": "f32", "engine": "simd", "isa": "avx2"}
        self.assertEqual(plot_bench.compulsory_bytes(row), 300 + 2 * 21 * 4)
        self.assertEqual(plot_bench.row_lanes(row), ("AVX2", 8))
        self.assertEqual(plot_bench.row_lanes({**row, "engine": "baseline"}), ("scalar", 1))
        self.assertEqual(plot_bench.row_lanes({**row, "isa": "avx512", "precision": "f64"}), ("AVX-512", 8))
        # Below the ridge the memory roof binds, above it the compute roof.
        self.assertEqual(plot_bench.roof(2.0, 10.0, 100.0), 20.0)
        self.assertEqual(plot_bench.roof(50.0, 10.0, 100.0), 100.0)

    def test_flop_counts_per_culling_mode(self):
        # The flops build's bench CSV has a culling column: off and bounded are told apart.
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            header = ["scene", "width", "height", "engine", "precision", "culling", "flops"]
            counts = [["s", 10, 10, "simd", "f32", "off", 5e9], ["s", 10, 10, "simd", "f32", "bounded", 1e7]]
            write_csv(tmp / "flops.csv", header, counts)
            flops = plot_bench.read_flops(tmp / "flops.csv")
        row = {"scene": "s", "width": 10, "height": 10, "engine": "simd", "precision": "f32", "median_s": 0.5}
        self.assertEqual(plot_bench.flops_of(flops, {**row, "culling": "off"}), 5e9)
        self.assertEqual(plot_bench.flops_of(flops, {**row, "culling": "bounded"}), 1e7)
        self.assertIsNone(plot_bench.flops_of(flops, {**row, "culling": "exact"}))

    def test_bandwidth_is_measured(self):
        bandwidth = plot_bench.measure_bandwidth(mib=8, reps=2)
        self.assertTrue(0 < bandwidth < 1e4, bandwidth)

    def test_without_flops_skips_the_roofline(self):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            write_csv(tmp / "bench.csv", COLUMNS, synthetic_rows()[:3])
            written = plot_bench.main([str(tmp / "bench.csv"), "--out", str(tmp)])
            self.assertEqual([p.name for p in written], ["time-vs-size.png"])

    def test_culling_modes_are_series_of_their_own(self):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            rows = []
            for culling, per_object in (("exact", 1e-4), ("off", 1e-2)):
                for k in (16, 96, 1000):
                    t = k * per_object
                    rows.append([f"gen-k{k}-s96", k, 1000, 500, "simd", "f64", 2, culling, 3, t, t, t, 2, 2600])
            # A scene file at 96 objects stays out of the series over objects.
            rows.append(["bench96", 96, 1000, 500, "simd", "f64", 2, "exact", 3, 50.0, 50.0, 50.0, 2, 2600])
            write_csv(tmp / "bench.csv", COLUMNS[:7] + ["culling"] + COLUMNS[7:], rows)
            read = plot_bench.read_rows([tmp / "bench.csv"])
            keys = {plot_bench.series_key(r) for r in read}
            # A CSV without the stepping column ran the default stepping.
            self.assertEqual(keys, {("simd", "f64", 2, "exact", "floor"), ("simd", "f64", 2, "off", "floor")})
            self.assertEqual(plot_bench.label(("simd", "f64", 2, "off", "floor")), "simd f64 t2 culling off")
            self.assertEqual(
                plot_bench.label(("simd", "f32", 2, "exact", "relaxed")), "simd f32 t2 culling exact stepping relaxed"
            )
            written = plot_bench.main([str(tmp / "bench.csv"), "--out", str(tmp)])
            self.assertEqual([p.name for p in written], ["time-vs-objects.png"])
            self.assertEqual(
                plot_bench.time_vs_objects([r for r in read if r["scene"] == "bench96"], tmp / "x.png"), None
            )
        # Files from before the culling column: simd ran exact culling.
        old = {"engine": "simd", "precision": "f64", "threads": 1}
        self.assertEqual(plot_bench.series_key(old)[3], "exact")
        self.assertEqual(plot_bench.series_key({**old, "engine": "baseline"})[3], "-")

    def test_flops_file_needs_its_columns(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "flops.csv"
            write_csv(path, ["scene", "flops"], [["x", 1]])
            with self.assertRaises(SystemExit) as e:
                plot_bench.read_flops(path)
            self.assertIn("missing columns", str(e.exception))


if __name__ == "__main__":
    unittest.main()
