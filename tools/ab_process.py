#!/usr/bin/env python3
"""Times whole `sphere render` processes, as a user times them, for one binary or several side by side.

    python3 tools/ab_process.py [--rounds N] BINARY_A [BINARY_B ...] -- SCENE [render options...]
    python3 tools/ab_process.py [--rounds N] --peer "COMMAND" [--peer-cwd DIR] BINARY -- SCENE [options...]

Each round runs every binary once (the order alternating), from spawn to exit, and records the process's wall time,
its CPU time (user + system) and its peak resident memory (the kernel's ru_maxrss, from wait4). Where the binary
writes --stats-json with the phases (load_time, prepare_time, wall_time, write_time), the medians of those are
printed too, and "outside the bands" is the share of the process spent anywhere but rendering bands (start-up,
loading, preparing, writing). With two or more binaries, for each after the first (B, C, ...) the median of the
per-round ratios A/B of the wall times (above 1: B is faster) is printed with its range and a 95% bootstrap interval
of the median (2,000 resamples of the rounds, fixed seed).

With --peer, A is another program, run as the user gives it (split like a shell line, no shell; in --peer-cwd if
given), for example the C++ SPHERE tracer's `./examples/sphere_miniapp --scenes=0 --dim=2000,1000` from its build
folder: its wall time, CPU time and peak memory are measured the same way, and A/B says how many times faster
`sphere` is. Standard library only: it runs without the tools' virtual environment.
"""

import argparse
import functools
import json
import os
import random
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def spawn(command: list[str], cwd: str | None = None, what: str = "") -> dict:
    """Runs `command` from spawn to exit: its wall time, CPU time and peak memory. If it fails, exits with its stderr,
    naming it as `what` (such as "the peer ") and its command line."""
    start = time.perf_counter()
    child = subprocess.Popen(command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    stderr = child.stderr.read().decode(errors="replace") if child.stderr else ""
    if status != 0:
        sys.exit(f"{what}{' '.join(command)} failed ({status}): {stderr.strip()}")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss / 1024}


@functools.cache
def writes_stats_json(binary: str) -> bool:
    """Whether `binary render` takes --stats-json: a build of an older commit may not, and is then timed without its
    phases."""
    help_text = subprocess.run([binary, "render", "--help"], capture_output=True, text=True, check=False).stdout
    return "--stats-json" in help_text


def run_once(binary: str, args: list[str], out_dir: Path) -> dict:
    stats = out_dir / "stats.json"
    stats.unlink(missing_ok=True)
    extra = ["--stats-json", str(stats)] if writes_stats_json(binary) else []
    row = spawn([binary, "render", *args, *extra])
    wall = row["wall"]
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
    parser.add_argument("--peer", help="another program's command line, timed as A against the one sphere binary")
    parser.add_argument("--peer-cwd", help="the folder to run the peer in")
    parser.add_argument("binaries", nargs="+", help="sphere binaries (the first is A, the others are timed against it)")
    if "--" not in sys.argv:
        parser.error("give the render's arguments after --: SCENE [options]")
    split = sys.argv.index("--")
    args = parser.parse_args(sys.argv[1:split])
    render_args = sys.argv[split + 1 :]
    if args.peer and len(args.binaries) != 1:
        parser.error("with --peer, give one sphere binary")
    if "-o" not in render_args and "--output" not in render_args:
        parser.error("give the output with -o (its extension picks the format the process writes)")
    # By position: the same binary may be given twice (to see the noise).
    names = [f"peer {args.peer}"] if args.peer else []
    names += args.binaries
    peer = shlex.split(args.peer) if args.peer else None
    rows: list[list[dict]] = [[] for _ in names]
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.rounds):
            order = range(len(names)) if i % 2 == 0 else reversed(range(len(names)))
            for k in order:
                if peer and k == 0:
                    rows[k].append(spawn(peer, args.peer_cwd, "the peer "))
                else:
                    rows[k].append(run_once(names[k], render_args, Path(tmp)))
    letters = [chr(ord("A") + k) if k < 26 else f"#{k + 1}" for k in range(len(names))]
    for letter, binary, own in zip(letters, names, rows):
        print(describe(f"{letter} {binary}", own))
    for letter, own in zip(letters[1:], rows[1:]):
        ratios = sorted(x["wall"] / y["wall"] for x, y in zip(rows[0], own))
        low, high = bootstrap_median(ratios)
        print(
            f"A/{letter} process time: median {statistics.median(ratios):.3f} "
            f"(range {ratios[0]:.3f}..{ratios[-1]:.3f}, 95% interval {low:.3f}..{high:.3f}, {len(ratios)} rounds; "
            f"above 1: {letter} is faster)"
        )
    return 0


def bootstrap_median(values: list[float], resamples: int = 2000) -> tuple[float, float]:
    """A 95% percentile-bootstrap interval of the median of `values` (a fixed seed: the same rounds, the same
    interval)."""
    rng = random.Random(25)
    medians = sorted(statistics.median(rng.choices(values, k=len(values))) for _ in range(resamples))
    return medians[int(0.025 * resamples)], medians[int(0.975 * resamples) - 1]


if __name__ == "__main__":
    sys.exit(main())
