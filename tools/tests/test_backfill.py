"""Backfill's choice of commits and its test of "the same program": tokens without comments and layout."""

from pathlib import Path

from sphere_tools import backfill


def test_comments_and_layout_do_not_change_the_tokens():
    a = "fn f<'a>(x: &'a str) -> char { let s = \"// not a comment\"; /* outer /* nested */ */ '\"' }"
    b = """/// Docs.
fn f<'a>(
    x: &'a str, // a remark
) -> char {
    let s = "// not a comment";
    '"'
}"""
    assert backfill.rust_tokens(a) == backfill.rust_tokens(b.replace("x: &'a str,", "x: &'a str"))
    # What the program computes does change them.
    assert backfill.rust_tokens(a) != backfill.rust_tokens(a.replace("not a comment", "not a comment!"))
    assert backfill.rust_tokens("let x = 1.0;") != backfill.rust_tokens("let x = 1.5;")
    raw = 'let r = r#"a " // b"#; let c = \'\\n\';'
    assert backfill.rust_tokens(raw) == ["let", "r", "=", 'r#"a " // b"#', ";", "let", "c", "=", "'\\n'", ";"]


def test_candidates_are_the_commits_that_touch_the_renderer():
    commits = backfill.candidates()
    assert commits and backfill.FIRST not in commits  # it touched only the tools
    docs_only = backfill.git("log", "-1", "--format=%H", "edf0691").strip()  # docs/mutants.md
    assert docs_only not in commits
    assert backfill.git("log", "-1", "--format=%H", "57393f3").strip() in commits  # the culling in src/
    # Oldest first: each commit's parent chain reaches the ones before it.
    first, last = commits[0], commits[-1]
    assert backfill.git("merge-base", "--is-ancestor", first, last) == ""


def test_a_comment_only_commit_has_the_key_of_its_predecessor():
    """1e985ac changed only a comment in exact.rs after 1446c6f: one program, so one build serves both."""
    a, b = (backfill.git("log", "-1", "--format=%H", c).strip() for c in ("1446c6f", "1e985ac"))
    assert backfill.source_key(a) == backfill.source_key(b)
    assert backfill.source_key(a) != backfill.source_key(backfill.git("log", "-1", "--format=%H", "57393f3").strip())


def test_backfill_records_each_commit_once_here_and_on_workers(sphere_bin, tmp_path, monkeypatch):
    """With the binary of a commit already in the backfill folder (so nothing is built), a backfill records
    that commit's rows labelled with it, serially and on two Dask workers alike; a second run finds it done."""
    import os
    import shutil

    from sphere_tools import track

    head = backfill.git("rev-parse", "HEAD").strip()
    work = tmp_path / "work"
    (work / "bin").mkdir(parents=True)
    shutil.copy2(sphere_bin, work / "bin" / head)
    monkeypatch.setenv("SPHERE_BACKFILL_DIR", str(work))
    monkeypatch.setattr(backfill, "WORK", work)
    monkeypatch.setattr(backfill, "candidates", lambda rev_range=None: [head])
    runs = {}
    for mode, kw in (("serial", {}), ("workers", {"workers": 2})):
        metrics_file = tmp_path / f"{mode}.jsonl"
        s = backfill.backfill(scenes=["sphere", "plane"], metrics_file=metrics_file, log=lambda _: None, **kw)
        assert s["recorded"] == 1 and not s["failed"], s
        rows = track.read_rows(metrics_file)
        assert [r["commit"] for r in rows] == [head, head] and all(r["build"]["built_from"] == head for r in rows)
        runs[mode] = [r["metrics"] for r in rows]
        again = backfill.backfill(scenes=["sphere"], metrics_file=metrics_file, log=lambda _: None, **kw)
        assert again["recorded"] == 0 and len(track.read_rows(metrics_file)) == 2
    assert runs["serial"] == runs["workers"]
    assert os.listdir(work / "bin") == [head]  # nothing was built


def test_a_failed_incremental_build_is_tried_again_from_a_clean_build(tmp_path, monkeypatch):
    """A commit is recorded as one that does not build only when a build after `cargo clean -p sphere` fails
    too: a broken incremental state once left a sound commit (c90df0f) failing to link. The broken state is
    cleaned, so the next commit's build does not fail on it again. Cargo is stubbed (no git, no build): it fails
    as that link did while the broken state is there, and `clean` removes it."""
    import shutil
    import subprocess

    work = tmp_path / "work"
    cache = work / "target" / "release" / "incremental"
    monkeypatch.setattr(backfill, "WORK", work)
    monkeypatch.setattr(backfill, "git", lambda *args, **kw: "")  # no worktree, no checkout
    monkeypatch.setattr(backfill, "source_key", lambda commit: f"key of {commit}")
    calls = []

    def cargo(unsound):
        def run(cmd, cwd, env, **kw):
            calls.append(cmd[1])
            assert env["CARGO_INCREMENTAL"] == "1"
            if cmd[1] == "clean":
                assert cmd[-2:] == ["-p", "sphere"], cmd
                shutil.rmtree(cache)
                return subprocess.CompletedProcess(cmd, 0, "", "")
            if (cache / "broken").exists():
                return subprocess.CompletedProcess(
                    cmd, 101, "", "error: linking with `cc` failed\nundefined hidden symbol"
                )
            if unsound:
                return subprocess.CompletedProcess(cmd, 101, "", "error[E0425]: cannot find value `x`")
            cache.mkdir(parents=True, exist_ok=True)
            binary = work / "target" / "release" / "sphere"
            binary.parent.mkdir(parents=True, exist_ok=True)
            binary.write_text("#!/bin/sh\n")
            return subprocess.CompletedProcess(cmd, 0, "", "")

        return run

    cache.mkdir(parents=True)
    (cache / "broken").write_text("")
    monkeypatch.setattr(backfill.subprocess, "run", cargo(False))
    messages = []
    sound = "a" * 40
    out, how = backfill.build(sound, log=messages.append, work=work)
    assert calls == ["build", "clean", "build"] and out == work / "bin" / sound and out.exists(), (calls, how)
    assert any("cleaning" in m and "linking with `cc` failed" in m for m in messages), messages
    # The next commit builds at the first try, incrementally.
    calls.clear()
    backfill.build("c" * 40, log=messages.append, work=work)
    assert calls == ["build"], calls

    calls.clear()
    cache.mkdir(parents=True, exist_ok=True)
    (cache / "broken").write_text("")
    monkeypatch.setattr(backfill.subprocess, "run", cargo(True))
    try:
        backfill.build("b" * 40, log=messages.append, work=work)
    except backfill.BuildFailed as e:
        assert "does not build" in str(e) and "E0425" in str(e), e
    else:
        raise AssertionError("a commit that fails after a clean too was taken as built")
    assert calls == ["build", "clean", "build"]


def test_a_build_past_its_time_limit_is_stopped_with_its_compiler_and_recorded_as_not_built(tmp_path, monkeypatch):
    """A commit whose crate keeps LLVM busy for an hour (57393f3 here) must not hold a backfill up: its build is
    stopped at `build_timeout`, the compiler it started included (cargo is stubbed by a script whose child
    sleeps as rustc would), and the commit gets a row that says so, without metrics."""
    import os
    import time

    from sphere_tools import track

    head = backfill.git("rev-parse", "HEAD").strip()
    bin_dir = tmp_path / "stub"
    bin_dir.mkdir()
    child = tmp_path / "child.pid"
    (bin_dir / "cargo").write_text(f"#!/bin/sh\nsleep 300 &\necho $! > {child}\nwait\n")
    (bin_dir / "cargo").chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    work = tmp_path / "work"
    (work / "src").mkdir(parents=True)
    monkeypatch.setattr(backfill, "WORK", work)
    monkeypatch.setattr(backfill, "git", lambda *args, **kw: "")  # no worktree, no checkout
    monkeypatch.setattr(backfill, "source_key", lambda commit: f"key of {commit}")
    monkeypatch.setattr(backfill, "candidates", lambda rev_range=None: [head])
    metrics_file = tmp_path / "metrics.jsonl"
    messages = []
    t0 = time.monotonic()
    s = backfill.backfill(metrics_file=metrics_file, log=messages.append, build_timeout=2)
    assert time.monotonic() - t0 < 30, "the build was not stopped at its limit"
    assert s["failed"] == [head] and s["recorded"] == 0, s
    [row] = track.read_rows(metrics_file)
    assert row["commit"] == head and row["note"] == "not built: stopped after 2 s (--build-timeout)", row
    assert "metrics" not in row
    assert any("stopped after 2 s" in m for m in messages), messages
    pid = int(child.read_text())
    for _ in range(50):
        try:
            state = (Path("/proc") / str(pid) / "status").read_text()
        except FileNotFoundError:
            break
        if "\nState:\tZ" in state:
            break
        time.sleep(0.1)
    else:
        raise AssertionError(f"the compiler's stand-in (pid {pid}) outlived the stopped build")


def test_a_backfill_folder_inside_the_checkout_is_refused_before_any_build(tmp_path, monkeypatch):
    """The checkout's Cargo workspace excludes only target/backfill: a SPHERE_BACKFILL_DIR elsewhere inside it made
    every build fail as "believes it's in a workspace when it's not", and each commit was recorded as one that does
    not build. Such a folder is refused with one line that says what to choose instead; outside the checkout and
    under target/backfill are accepted."""
    import shutil

    import pytest

    from sphere_tools import ours
    from sphere_tools.errors import UserError

    monkeypatch.setattr(backfill, "source_key", lambda commit: f"key of {commit}")

    def built(work):
        monkeypatch.setattr(backfill, "WORK", work)
        (work / "bin").mkdir(parents=True, exist_ok=True)
        (work / "bin" / ("a" * 40)).write_text("")  # already built: nothing runs
        return backfill.build("a" * 40, work=work)

    inside = ours.REPO / "target" / "elsewhere-test" / str(tmp_path.name)
    with pytest.raises(UserError, match="lies inside this checkout.*outside it or under target/backfill"):
        backfill.build("a" * 40, work=inside)
    assert not inside.exists()
    assert built(tmp_path / "outside")[0] == tmp_path / "outside" / "bin" / ("a" * 40)
    under = ours.REPO / "target" / "backfill" / f"test-{tmp_path.name}"
    try:
        assert built(under)[0] == under / "bin" / ("a" * 40)
    finally:
        shutil.rmtree(under, ignore_errors=True)
