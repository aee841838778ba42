"""tools/ab_process.py: whole processes timed side by side, with their phases and peak memory."""

import subprocess
import sys
from pathlib import Path

from sphere_tools.ours import REPO

SCRIPT = REPO / "tools" / "ab_process.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], check=False, capture_output=True, text=True, timeout=300
    )


def test_two_binaries_side_by_side(sphere_bin, tmp_path: Path):
    out = tmp_path / "o.ppm"
    scene = REPO / "scenes" / "sphere.json"
    r = run("--rounds", "3", str(sphere_bin), str(sphere_bin), "--", str(scene), "--size", "64x32", "-o", str(out))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("A ") and lines[1].startswith("B "), r.stdout
    for line in lines[:2]:
        # The phases come from the binary's --stats-json; the memory from the kernel.
        assert "peak " in line and "load " in line and "prepare " in line and "outside the bands " in line, line
    assert "A/B process time: median " in lines[2] and "3 rounds" in lines[2], r.stdout
    assert out.exists() and out.read_bytes().startswith(b"P6\n64 32\n255\n")


def test_several_binaries_each_against_the_first(sphere_bin, tmp_path: Path):
    out = tmp_path / "o.ppm"
    scene = REPO / "scenes" / "sphere.json"
    b = str(sphere_bin)
    r = run("--rounds", "4", b, b, b, "--", str(scene), "--size", "32x16", "-o", str(out))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert [line[:2] for line in lines[:3]] == ["A ", "B ", "C "], r.stdout
    for line, letter in zip(lines[3:], "BC"):
        assert line.startswith(f"A/{letter} process time: median "), r.stdout
        assert "95% interval " in line and "4 rounds" in line and f"above 1: {letter} is faster" in line, line
        # The interval holds the median (a resampled median lies within the values' range).
        median = float(line.split("median ")[1].split()[0])
        low, high = (float(x) for x in line.split("95% interval ")[1].split(",")[0].split(".."))
        assert low <= median <= high, line
    assert len(lines) == 5, r.stdout


def test_a_binary_without_stats_json_is_timed_without_its_phases(sphere_bin, tmp_path: Path):
    # A stand-in for the build of an older commit: `render --help` does not list --stats-json, and the option would
    # be refused; the render is timed all the same, without the phases.
    old = tmp_path / "old-sphere"
    old.write_text(
        "#!/bin/sh\n"
        'for a in "$@"; do\n'
        '  [ "$a" = --help ] && { echo "render options: --size --threads -o"; exit 0; }\n'
        '  [ "$a" = --stats-json ] && { echo "unexpected argument --stats-json" >&2; exit 2; }\n'
        "done\n"
        f'exec "{sphere_bin}" "$@"\n'
    )
    old.chmod(0o755)
    out = tmp_path / "o.ppm"
    scene = REPO / "scenes" / "sphere.json"
    r = run("--rounds", "2", str(old), str(sphere_bin), "--", str(scene), "--size", "32x16", "-o", str(out))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("A ") and "peak " in lines[0] and "load " not in lines[0], r.stdout
    assert "load " in lines[1] and "outside the bands " in lines[1], r.stdout
    assert "A/B process time: median " in lines[2], r.stdout


def test_a_failing_render_is_reported(sphere_bin, tmp_path: Path):
    r = run(str(sphere_bin), "--", str(tmp_path / "missing.json"), "-o", str(tmp_path / "o.ppm"))
    assert r.returncode != 0
    assert "missing.json" in r.stderr, r.stderr
    r = run(str(sphere_bin), "--", str(REPO / "scenes" / "sphere.json"))
    assert r.returncode == 2 and "-o" in r.stderr, r.stderr


def test_a_peer_program_against_sphere(sphere_bin, tmp_path: Path):
    # A stand-in for a peer tracer: a program that takes 0.3 s and writes a file in its own folder.
    peer = f"{sys.executable} -c \"import time; time.sleep(0.3); open('peer.ppm', 'w').write('P6')\""
    out = tmp_path / "o.ppm"
    scene = REPO / "scenes" / "sphere.json"
    r = run(
        "--rounds",
        "2",
        "--peer",
        peer,
        "--peer-cwd",
        str(tmp_path),
        str(sphere_bin),
        "--",
        str(scene),
        "--size",
        "32x16",
        "-o",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("A peer ") and "peak " in lines[0], r.stdout
    assert lines[1].startswith(f"B {sphere_bin}"), r.stdout
    # The peer's own time is measured: 0.3 s at least.
    assert float(lines[0].split("process ")[1].split(" s")[0]) >= 0.3, lines[0]
    assert "A/B process time: median " in lines[2] and "2 rounds" in lines[2], r.stdout
    assert (tmp_path / "peer.ppm").exists() and out.exists()
    r = run("--peer", peer, str(sphere_bin), str(sphere_bin), "--", str(scene), "-o", str(out))
    assert r.returncode == 2 and "one sphere binary" in r.stderr, r.stderr
    r = run(
        "--rounds",
        "1",
        "--peer",
        f"{sys.executable} -c 'raise SystemExit(3)'",
        str(sphere_bin),
        "--",
        str(scene),
        "--size",
        "8x4",
        "-o",
        str(out),
    )
    assert r.returncode != 0 and "the peer" in r.stderr and "failed" in r.stderr, r.stderr
