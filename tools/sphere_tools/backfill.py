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

import os
import shutil
import subprocess
import time
from pathlib import Path

from sphere_tools import ours, track

WORK = ours.REPO / "target" / "backfill"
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


def build(commit: str, log=print) -> Path:
    """The `sphere` binary of `commit`, built in the shared worktree unless target/backfill/bin has it."""
    out = WORK / "bin" / commit
    if out.exists():
        return out
    src = WORK / "src"
    if not (src / ".git").exists():
        WORK.mkdir(parents=True, exist_ok=True)
        git("worktree", "add", "--force", "--detach", str(src), commit)
    else:
        git("checkout", "--quiet", "--force", "--detach", commit, cwd=src)
    env = dict(os.environ, CARGO_TARGET_DIR=str(WORK / "target"), CARGO_PROFILE_RELEASE_DEBUG="false")
    # Incremental compilation in release: successive commits differ in a few files of one crate.
    env["CARGO_INCREMENTAL"] = "1"
    t0 = time.perf_counter()
    proc = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "sphere"],
        cwd=src,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise BuildFailed(f"{commit[:10]} does not build: {proc.stderr.strip()[-2000:]}")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    shutil.copy2(WORK / "target" / "release" / "sphere", tmp)
    tmp.replace(out)
    log(f"{commit[:10]}: built in {time.perf_counter() - t0:.0f} s")
    return out


class BuildFailed(RuntimeError):
    pass


def backfill(
    rev_range=None, engines="default", precisions=None, scenes=None, limit=None, log=print, metrics_file=None
) -> dict:
    """Builds and records every candidate commit of `rev_range` without clean rows in `metrics_file`, oldest
    first. `engines`: "default" (the engine each build lists first), "all", or a list. Returns counts and the
    seconds spent building and rendering."""
    metrics_file = metrics_file or track.METRICS_FILE
    todo = [c for c in candidates(rev_range) if c not in recorded(track.read_rows(metrics_file))]
    if limit is not None:
        todo = todo[:limit]
    log(f"backfill: {len(todo)} commits to record")
    summary = {"recorded": 0, "failed": [], "build_seconds": 0.0, "render_seconds": 0.0}
    for commit in todo:
        t0 = time.perf_counter()
        try:
            binary = build(commit, log)
        except BuildFailed as e:
            log(str(e))
            summary["failed"].append(commit)
            continue
        t1 = time.perf_counter()
        renderer = ours.Binary(binary)
        names = renderer.engines()
        chosen = names[:1] if engines == "default" else names if engines == "all" else list(engines)
        track.track(
            scenes=scenes,
            engines=[e for e in chosen if e in names],
            precisions=precisions or ["f64"],
            log=log,
            metrics_file=metrics_file,
            renderer=renderer,
            commit=commit,
        )
        summary["build_seconds"] += t1 - t0
        summary["render_seconds"] += time.perf_counter() - t1
        summary["recorded"] += 1
    return summary
