"""tools/perf_inline.py: perf samples of a render attributed to the renderer's inlined call chains."""

import re
import subprocess
import sys
from pathlib import Path

from sphere_tools.ours import REPO

SCRIPT = REPO / "tools" / "perf_inline.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], check=False, capture_output=True, text=True, timeout=300
    )


def record(sphere_bin: Path, tmp_path: Path) -> Path:
    data = tmp_path / "perf.data"
    scene = REPO / "scenes" / "showcase.json"
    out = tmp_path / "o.ppm"
    subprocess.run(
        ["perf", "record", "-F", "4000", "-o", str(data), str(sphere_bin), "render", str(scene)]
        + ["--size", "320x180", "--threads", "1", "-o", str(out)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return data


def rows(stdout: str) -> list[tuple[float, str]]:
    lines = stdout.splitlines()
    # The header: how many samples of which binary.
    assert re.match(r"^\d+ samples of \S+", lines[0]), stdout
    return [(float(line.split("%")[0]), line.split("%", 1)[1].strip()) for line in lines[1:]]


def test_the_march_and_its_scene_distance_come_apart(sphere_bin, tmp_path: Path):
    data = record(sphere_bin, tmp_path)
    r = run(str(data), str(sphere_bin), "--depth", "1", "--top", "100")
    assert r.returncode == 0, r.stderr
    found = rows(r.stdout)
    assert abs(sum(p for p, _ in found) - 100.0) <= 0.05 * len(found) + 0.01, r.stdout
    # The march loop of src/integrator/march.rs holds most of a render's samples, by its lines.
    march = sum(p for p, key in found if "@march.rs:" in key)
    assert march > 30.0, r.stdout
    # Deeper, the march's call of the scene distance leads into the culling strategy.
    r = run(str(data), str(sphere_bin), "--depth", "3", "--top", "100")
    assert r.returncode == 0, r.stderr
    assert any("@march.rs:" in key and "nearest@" in key for _, key in rows(r.stdout)), r.stdout
    # --match keeps the samples of one part (fewer than all), shown by their innermost frames.
    r = run(str(data), str(sphere_bin), "--match", "nearest@", "--top", "1000")
    assert r.returncode == 0, r.stderr
    head = r.stdout.splitlines()[0].split()
    total, matching = int(head[0]), int(head[-2])
    assert 0 < matching < total, r.stdout
    shown = rows(r.stdout)
    # Each row is rounded to 0.1%.
    assert abs(sum(p for p, _ in shown) - 100.0 * matching / total) <= 0.05 * len(shown) + 0.01, r.stdout


def test_another_binary_is_refused(sphere_bin, tmp_path: Path):
    data = record(sphere_bin, tmp_path)
    r = run(str(data), "/bin/true")
    assert r.returncode != 0
    assert "no samples of /bin/true" in r.stderr and "the binary that was recorded" in r.stderr, r.stderr
