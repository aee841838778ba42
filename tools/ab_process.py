#!/usr/bin/env python3
"""Times whole `sphere render` processes, as a user times them, for one binary or two side by side.

    python3 tools/ab_process.py [--rounds N] BINARY_A [BINARY_B] -- SCENE [render options...]

Each round runs every binary once (the order alternating), from spawn to exit, and records the process's wall time,
its CPU time (user + system) and its peak resident memory (the kernel's ru_maxrss, from wait4). Where the binary
writes --stats-json with the phases (load_time, prepare_time, wall_time, write_time), the medians of those are
printed too, and "outside the bands" is the share of the process spent anywhere but rendering bands (start-up,
loading, preparing, writing). With two binaries, the median of the per-round ratios A/B of the wall times (above 1:
B is faster) is printed with its range. Standard library only: it runs without the tools' virtual environment.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_once(binary: str, args: list[str], out_dir: Path) -> dict:
    stats = out_dir / "stats.json"
    stats.unlink(missing_ok=True)
    command = [binary, "render", *args, "--stats-json", str(stats)]
    start = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    stderr = child.stderr.read().decode(errors="replace") if child.stderr else ""
    if status != 0:
        sys.exit(f"{' '.join(command)} failed ({status}): {stderr.strip()}")
    row = {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss / 1024}
    if stats.exists():
        phases = json.loads(stats.read_text())
        for key in ("load_time", "prepare_time", "wall_time", "write_time"):
            if key in phases:
                row[key] = phases[key]
        if "wall_time" in phases:
            bands = phases["wall_time"] - phases.get("prepare_time", 0.0)
            row["outside"] = (wall - bands) / wall
    return row


def describe(name: str, rows: list[dict]) -> str:
    def med(key: str) -> float:
        return statistics.median(r[key] for r in rows)

    text = f"{name}: process {med('wall'):.3f} s, cpu {med('cpu'):.3f} s, peak {med('peak_mb'):.1f} MB"
    if all("outside" in r for r in rows):
        phases = ", ".join(
            f"{label} {1e3 * med(key):.1f} ms"
            for key, label in [("load_time", "load"), ("prepare_time", "prepare"), ("write_time", "write after")]
            if all(key in r for r in rows)
        )
        outside = sorted(r["outside"] for r in rows)
        text += (
            f"; render {med('wall_time'):.3f} s ({phases}); outside the bands {statistics.median(outside):.1%}"
            f" (range {outside[0]:.1%}..{outside[-1]:.1%})"
        )
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=9, help="rounds (default 9)")
    parser.add_argument("binaries", nargs="+", help="one or two sphere binaries")
    if "--" not in sys.argv:
        parser.error("give the render's arguments after --: SCENE [options]")
    split = sys.argv.index("--")
    args = parser.parse_args(sys.argv[1:split])
    render_args = sys.argv[split + 1 :]
    if len(args.binaries) > 2:
        parser.error("one or two binaries")
    if "-o" not in render_args and "--output" not in render_args:
        parser.error("give the output with -o (its extension picks the format the process writes)")
    # By position: the same binary may be given twice (to see the noise).
    rows: list[list[dict]] = [[] for _ in args.binaries]
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.rounds):
            order = range(len(args.binaries)) if i % 2 == 0 else reversed(range(len(args.binaries)))
            for k in order:
                rows[k].append(run_once(args.binaries[k], render_args, Path(tmp)))
    for name, binary, own in zip(["A", "B"], args.binaries, rows):
        print(describe(f"{name} {binary}", own))
    if len(args.binaries) == 2:
        a, b = rows
        ratios = sorted(x["wall"] / y["wall"] for x, y in zip(a, b))
        print(
            f"A/B process time: median {statistics.median(ratios):.3f} "
            f"(range {ratios[0]:.3f}..{ratios[-1]:.3f}, {len(ratios)} rounds; above 1: B is faster)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
