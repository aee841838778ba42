"""The tools' answers to ordinary mistakes: one line on stderr naming the file, argument or field, exit 2, no
traceback; a bug says "internal error" and exits 101 (tools/sphere_tools/errors.py; README, "Exit codes")."""

import random
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sphere_tools import cli, errors, exr, references

TOOLS = Path(__file__).resolve().parents[1]


def run(*args):
    """The verb in a process of its own, as a user runs it."""
    proc = subprocess.run(
        [str(TOOLS / "sphere-tools"), *map(str, args)], capture_output=True, text=True, check=False, timeout=300
    )
    return proc.returncode, proc.stderr


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def small_exr(tmp_path_factory):
    path = tmp_path_factory.mktemp("img") / "small.exr"
    z = np.zeros((10, 16), np.float32)
    exr.write(path, {"R": z, "G": z, "B": z, "object_id": z - 1}, lossless=True)
    return path


def test_compare_mistakes(tmp_path, small_exr):
    ref = references.REFERENCES / "sphere.exr"
    code, err = run("compare", tmp_path / "missing.exr", ref)
    assert code == 2 and "missing.exr: no such file" in one_line(err)
    text = tmp_path / "text.exr"
    text.write_text("not an image")
    code, err = run("compare", text, ref, "--out", tmp_path / "r1")
    assert code == 2 and "text.exr: not an EXR image" in one_line(err)
    assert not (tmp_path / "r1").exists()  # a failed compare leaves no empty report folder
    code, err = run("compare", small_exr, ref, "--out", tmp_path / "r2")
    line = one_line(err)
    assert code == 2 and "ours 16x10, the reference 320x180" in line and "--size 320x180" in line, line
    assert not (tmp_path / "r2").exists()


def test_reference_mistakes(tmp_path):
    code, err = run("reference", tmp_path / "nope.json")
    assert code == 2 and "nope.json: no such file" in one_line(err)
    bad = tmp_path / "bad.json"
    bad.write_text('{"camera": ')
    code, err = run("reference", bad)
    assert code == 2 and "bad.json:1:12: malformed JSON" in one_line(err)
    bad.write_text('{"objects": []}')
    code, err = run("reference", bad)
    assert code == 2 and "missing field 'camera'" in one_line(err)
    code, err = run("reference", references.SCENES / "sphere.json", "-o", tmp_path / "x.png")
    assert code == 2 and "x.png: expected a .exr file name" in one_line(err)
    (tmp_path / "dir.exr").mkdir()
    code, err = run("reference", references.SCENES / "sphere.json", "-o", tmp_path / "dir.exr")
    assert code == 2 and "is a folder, not a file name" in one_line(err)
    blocked = tmp_path / "file"
    blocked.write_text("")
    code, err = run("reference", references.SCENES / "sphere.json", "-o", blocked / "x.exr")
    assert code == 2 and "is not a folder" in one_line(err)


def test_other_verbs_mistakes(tmp_path):
    code, err = run("sdfcheck", "--kinds", "nope")
    assert code == 2 and "--kinds: no such kind: nope (known:" in one_line(err)
    code, err = run("history", "--metrics", tmp_path / "none.jsonl")
    assert code == 2 and "metrics file" in one_line(err) and "none.jsonl: no such file" in err
    code, err = run("heatmap", tmp_path / "none.exr")
    assert code == 2 and "none.exr: no such file" in one_line(err)
    code, err = run("sweep", "--scenes", "sphere", "-o", tmp_path / "x.txt")
    assert code == 2 and "x.txt: expected a .csv file name" in one_line(err)
    code, err = run("dashboard", "-o", references.SCENES / "sphere.json")
    assert code == 2 and "exists and is not a folder" in one_line(err)


def test_a_bug_says_internal_error_with_its_own_exit_code(monkeypatch, capsys):
    def broken(args):
        raise ZeroDivisionError("division by zero")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    for action in parser._subparsers._group_actions[0].choices.values():
        if action.prog.endswith("heatmap"):
            action.set_defaults(func=broken)
    assert cli.main(["heatmap", "x.exr"]) == errors.INTERNAL
    err = capsys.readouterr().err
    assert "internal error (a bug in sphere-tools" in err and "Traceback" in err


def test_the_readers_survive_malformed_files(tmp_path):
    """Fuzzing the tools' readers as tests/fuzz_parse.rs does the scene parser: truncated and corrupted scene
    JSON and EXR files are user errors (exit 2 in the CLI), never another exception."""
    from sphere_tools import scene as scene_mod

    rng = random.Random(7)
    good_scene = (references.SCENES / "showcase.json").read_bytes()
    good_exr = (references.REFERENCES / "sphere.exr").read_bytes()
    for i in range(60):
        for good, read in ((good_scene, scene_mod.load), (good_exr, exr.read)):
            data = bytearray(good[: rng.randrange(len(good))] if i % 2 else good)
            for _ in range(rng.randrange(1, 8)):
                if data:
                    data[rng.randrange(len(data))] = rng.randrange(256)
            path = tmp_path / f"fuzz{i}"
            path.write_bytes(bytes(data))
            try:
                read(path)
            except errors.UserError:
                pass
