"""Metrics of past commits: `backfill` builds each commit from its own source and records its rows with `track`.

The unit of work is one commit: check it out in one reused worktree (target/backfill/src; one path, so cargo's
incremental cache and the dependencies in the one shared target directory target/backfill/target carry from
commit to commit), build its `sphere` binary, keep it as target/backfill/bin/SHA, and render every scene of
this checkout's reference manifest with it against this checkout's references. Scenes and references are
today's for every commit, so a figure that moves between two commits was moved by the renderer, not by its
inputs. A binary that lacks a flag (no `--precision` before it existed) is recorded for what it can do, with a
note in the rows it could not make.

Candidates are the commits that can move pixels: those touching src/, Cargo.toml or Cargo.lock (a scene file's
change moves no pixel here, since every commit renders today's scenes)."""

import functools
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

from sphere_tools import ours, track
from sphere_tools.errors import UserError

# Worktrees, target directories and binaries of backfill builds (SPHERE_BACKFILL_DIR moves them; Dask workers
# started from this process inherit it).
WORK = Path(os.environ.get("SPHERE_BACKFILL_DIR", ours.REPO / "target" / "backfill"))
PIXEL_PATHS = ["src", "Cargo.toml", "Cargo.lock"]
# The commit that brought the reference tools (tools/sphere_tools/reference.py): history starts there.
FIRST = "8549635d3cefe1b0eb332b0227667bd9ba994497"


def git(*args, cwd=ours.REPO) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout


def candidates(rev_range: str | None = None) -> list[str]:
    """Full hashes of the commits of `rev_range` (default: from FIRST to HEAD, both included) that touch
    PIXEL_PATHS, oldest first in topological order."""
    rev_range = rev_range or f"{FIRST}^..HEAD"
    out = git("rev-list", "--topo-order", "--reverse", rev_range, "--", *PIXEL_PATHS)
    return out.split()


def recorded(rows: list[dict]) -> set[str]:
    """Commits with at least one clean row."""
    return {r["commit"] for r in rows if not r.get("dirty")}


def rust_tokens(text: str) -> list[str]:
    """The tokens of Rust source without comments and whitespace: two files with the same tokens compile to the
    same program (doc comments only feed rustdoc). Strings, raw strings and char literals stay whole."""
    tokens, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            tokens.append(text[i : j + 1])
            i = j + 1
        elif c == "'":
            if i + 1 < n and text[i + 1] == "\\":  # an escaped char literal
                j = text.find("'", i + 2)
                j = n if j < 0 else j
                tokens.append(text[i : j + 1])
                i = j + 1
            elif i + 2 < n and text[i + 2] == "'":  # a char literal
                tokens.append(text[i : i + 3])
                i += 3
            else:  # a lifetime or label
                tokens.append("'")
                i += 1
        elif c.isalnum() or c == "_":
            j = i
            while j < n and (text[j].isalnum() or text[j] == "_"):
                j += 1
            word = text[i:j]
            hashes = 0
            while j + hashes < n and text[j + hashes] == "#":
                hashes += 1
            if word in ("r", "br", "cr") and j + hashes < n and text[j + hashes] == '"':  # a raw string
                end = text.find('"' + "#" * hashes, j + hashes + 1)
                end = n if end < 0 else end + 1 + hashes
                tokens.append(text[i:end])
                i = end
            else:
                tokens.append(word)
                i = j
        else:
            tokens.append(c)
            i += 1
    return tokens


def source_key(commit: str) -> str:
    """A hash of what the binary of `commit` is compiled from: the tokens of every .rs file under src/, and the
    exact bytes of every other file under src/ and of Cargo.toml and Cargo.lock. Commits with equal keys differ
    only in comments and layout, and build the same program."""
    import hashlib

    listing = git("ls-tree", "-r", commit, "--", "src", "Cargo.toml", "Cargo.lock").splitlines()
    h = hashlib.sha256()
    for line in sorted(listing, key=lambda entry: entry.split("\t", 1)[1]):
        meta, path = line.split("\t", 1)
        blob = subprocess.run(
            ["git", "cat-file", "blob", meta.split()[2]], cwd=ours.REPO, capture_output=True, check=True
        ).stdout
        h.update(path.encode() + b"\0")
        if path.endswith(".rs"):
            h.update("\x1f".join(rust_tokens(blob.decode())).encode())
        else:
            h.update(blob)
        h.update(b"\0")
    return h.hexdigest()


# Backfill builds are release builds (opt-level 3) without debug info. A lower level was tried to cut their
# cost: at level 1 one commit (57393f3) still spent over 11 minutes of CPU in the renderer's crate, so the
# release level stays, and with it times comparable to a release build's.
OPT_LEVEL = 3


def build(commit: str, log=print, work: Path | None = None, timeout: float | None = None) -> tuple[Path, dict]:
    """The `sphere` binary of `commit` and how it was made ({opt_level, seconds, built_from}). A commit whose
    source_key equals an already built commit's reuses that binary (built_from names it). `work` holds the
    worktree and target directory (default WORK; each Dask worker process has its own); binaries are shared
    in WORK/bin. `timeout`: seconds a cargo command may take; a build stopped there is a BuildFailed whose note
    says so, with no clean retry (a crate that keeps LLVM busy for an hour would keep it busy again)."""
    work = work or WORK
    repo, where = ours.REPO.resolve(), work.resolve()
    if where.is_relative_to(repo) and not where.is_relative_to(repo / "target" / "backfill"):
        # This checkout's Cargo.toml is a workspace that excludes only target/backfill: any other folder inside
        # it would claim the checked-out commits as its members ("believes it's in a workspace when it's not").
        raise UserError(
            f"backfill folder {work} (SPHERE_BACKFILL_DIR) lies inside this checkout, whose Cargo workspace would "
            "take in every commit built there: choose a folder outside it or under target/backfill"
        )
    keys_file = WORK / "bin" / "keys.json"
    keys = json.loads(keys_file.read_text()) if keys_file.exists() else {}
    key = source_key(commit)
    out = WORK / "bin" / commit
    if out.exists():
        return out, {"opt_level": OPT_LEVEL, "seconds": 0.0, "built_from": commit}
    if key in keys and (WORK / "bin" / keys[key]).exists():
        return WORK / "bin" / keys[key], {"opt_level": OPT_LEVEL, "seconds": 0.0, "built_from": keys[key]}
    src = work / "src"
    if not (src / ".git").exists():
        work.mkdir(parents=True, exist_ok=True)
        git("worktree", "add", "--force", "--detach", str(src), commit)
    else:
        git("checkout", "--quiet", "--force", "--detach", commit, cwd=src)
    env = dict(os.environ, CARGO_TARGET_DIR=str(work / "target"), CARGO_PROFILE_RELEASE_DEBUG="false")
    # Incremental compilation: successive commits differ in a few files of one crate.
    env["CARGO_INCREMENTAL"] = "1"
    t0 = time.perf_counter()
    cmd = ["cargo", "build", "--release", "--quiet", "--bin", "sphere"]
    if timeout is not None:
        # GNU timeout runs cargo in a process group of its own and signals the whole group, rustc included.
        cmd = ["timeout", "--kill-after=30", str(round(timeout)), *cmd]

    def attempt(what: str) -> subprocess.CompletedProcess:
        proc = subprocess.run(cmd, cwd=src, env=env, capture_output=True, text=True, check=False)
        if timeout is not None and proc.returncode in (124, 137):
            limit = f"stopped after {_duration(timeout)} (--build-timeout)"
            raise BuildFailed(f"{commit[:10]}: {what} was {limit}", note=f"not built: {limit}")
        return proc

    proc = attempt("the build")
    if proc.returncode != 0:
        # Incremental state can break a sound build: c90df0f failed to link here with "undefined hidden
        # symbol" errors left by the incremental cache of the commit before. Once more from scratch before the
        # commit is recorded as one that does not build (which a rerun would never retry). The renderer's own
        # artifacts are cleaned (`cargo clean -p sphere`: its library, whose fingerprint says it is fresh, and
        # its incremental cache), not bypassed: a build without incremental compilation left the broken cache
        # in place, and every later commit then failed its first build too (sessions 18-19: each commit built
        # twice).
        first = next((line for line in proc.stderr.splitlines() if line.startswith("error")), "no error line")
        log(f"{commit[:10]}: the incremental build failed ({first[:160]}); cleaning the renderer's build, again")
        clean = ["cargo", "clean", "--release", "--quiet", "-p", "sphere"]
        subprocess.run(clean, cwd=src, env=env, capture_output=True, text=True, check=False)
        proc = attempt("the build from clean")
    if proc.returncode != 0:
        raise BuildFailed(f"{commit[:10]} does not build: {proc.stderr.strip()[-2000:]}")
    seconds = time.perf_counter() - t0
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{commit}.{os.getpid()}.tmp")
    shutil.copy2(work / "target" / "release" / "sphere", tmp)
    tmp.replace(out)
    keys = json.loads(keys_file.read_text()) if keys_file.exists() else {}
    keys[key] = commit
    keys_tmp = keys_file.with_name(f".keys.{os.getpid()}.tmp")
    keys_tmp.write_text(json.dumps(keys, indent=1))
    keys_tmp.replace(keys_file)
    log(f"{commit[:10]}: built in {seconds:.0f} s")
    return out, {"opt_level": OPT_LEVEL, "seconds": round(seconds, 1), "built_from": commit}


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.0f} minutes" if seconds >= 120 else f"{seconds:.0f} s"


class BuildFailed(RuntimeError):
    """`note`: what the row of a commit that did not build says (the error's last line, or the time limit)."""

    def __init__(self, message: str, note: str | None = None):
        super().__init__(message)
        self.note = note or f"does not build: {message.strip().splitlines()[-1]}"


def record(
    commit: str, engines="default", precisions=None, scenes=None, time_runs=1, log=print, build_timeout=None
) -> dict:
    """One commit, the unit of work: its build, then its renders scored; {rows, build_seconds, render_seconds}
    (rows not yet written), or {failed: message, note: what its row says}. On a Dask worker the build uses a work
    folder of the worker process's own, so that concurrent builds do not share a worktree."""
    work = None
    try:
        from distributed import get_worker

        work = WORK / f"worker-{get_worker().name}"
    except (ImportError, ValueError):
        pass
    t0 = time.perf_counter()
    try:
        binary, how = build(commit, log, work, timeout=build_timeout)
    except BuildFailed as e:
        return {"failed": str(e), "note": e.note}
    t1 = time.perf_counter()
    renderer = ours.Binary(binary)
    names = renderer.engines()
    chosen = names[:1] if engines == "default" else names if engines == "all" else list(engines)
    rows = track.track(
        scenes=scenes,
        engines=[e for e in chosen if e in names],
        precisions=precisions or ["f64"],
        log=log,
        metrics_file=None,
        renderer=renderer,
        commit=commit,
        extra={"build": how},
        time_runs=time_runs,
    )
    return {"rows": rows, "build_seconds": t1 - t0, "render_seconds": time.perf_counter() - t1}


def backfill(
    rev_range=None,
    engines="default",
    precisions=None,
    scenes=None,
    limit=None,
    log=print,
    metrics_file=None,
    time_runs=1,
    workers=None,
    scheduler=None,
    newest_first=True,
    build_timeout=None,
) -> dict:
    """Builds and records every candidate commit of `rev_range` without clean rows in `metrics_file`, newest
    first (or oldest), here or on a Dask cluster (`workers`, `scheduler`: one task per commit). Each commit's rows are
    appended as it finishes, so an interrupted backfill resumes where it stopped. `engines`: "default" (the
    engine each build lists first), "all", or a list. `build_timeout`: seconds a commit's build may take (then it
    is recorded as not built, with a note). Returns counts and the seconds spent building and
    rendering."""
    metrics_file = metrics_file or track.METRICS_FILE
    todo = [c for c in candidates(rev_range) if c not in recorded(track.read_rows(metrics_file))]
    # Newest first by default: the history near HEAD is what the gate and `moved` use most, and here the
    # newer commits also build faster (one commit of 2026-12-13 took its crate over 30 CPU minutes).
    if newest_first:
        todo.reverse()
    if limit is not None:
        todo = todo[:limit]
    log(f"backfill: {len(todo)} commits to record")
    summary = {"recorded": 0, "failed": [], "build_seconds": 0.0, "render_seconds": 0.0}
    args = (engines, precisions, scenes, time_runs)
    one = functools.partial(record, build_timeout=build_timeout)
    if workers or scheduler:
        from sphere_tools import cluster

        tasks = [(f"backfill-{c}", one, (c, *args)) for c in todo]
        finished = ((key.removeprefix("backfill-"), out) for key, out in cluster.run(tasks, workers, scheduler, log))
    else:
        finished = ((c, one(c, *args, log=log)) for c in todo)
    for commit, out in finished:
        if "failed" in out:
            log(out["failed"])
            summary["failed"].append(commit)
            # Recorded too, as a row without metrics, so that a rerun does not build it again.
            note = {"commit": commit, "commit_date": ours.git_commit_date(commit), "dirty": False}
            note.update(scene="*", engine="*", precision="*", note=out["note"])
            track.append_rows(metrics_file, [note])
            continue
        track.append_rows(metrics_file, out["rows"])
        summary["build_seconds"] += out["build_seconds"]
        summary["render_seconds"] += out["render_seconds"]
        summary["recorded"] += 1
        log(f"{commit[:10]}: recorded {len(out['rows'])} rows (build {out['build_seconds']:.0f} s)")
    return summary
