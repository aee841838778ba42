"""Metrics over commits: `track` appends one JSON line per (commit, scene, engine, precision) to
reference/metrics.jsonl (history.py reads them in git order; backfill.py records past commits)."""

import datetime
import json
import os
import statistics
from pathlib import Path

from sphere_tools import exr, metrics, ours, references

METRICS_FILE = references.REFERENCES / "metrics.jsonl"


def track(
    scenes=None,
    engines=None,
    precisions=None,
    log=print,
    metrics_file=METRICS_FILE,
    renderer=None,
    commit=None,
    extra=None,
    time_runs=1,
) -> list[dict]:
    """Renders every scene with a reference in every engine and precision with `renderer` (default
    `ours.backend()`: the module in this process, or SPHERE_BIN), scores it and appends a row per render.

    Rows are labelled with `commit` (default: the checkout's HEAD, which the module must have been built from)
    and its date. A render the binary cannot make (an older build without `--precision`, say) or that fails
    is recorded as a row with a `note` and no metrics, so that a rerun knows it was tried. `extra` is merged
    into every row (backfill says there how the binary was built). With `time_runs` > 1 each render is repeated
    and the row's times are medians (the images are the same: renders are deterministic)."""
    renderer = renderer or ours.backend()
    manifest = references.load_manifest()
    scenes = scenes or sorted(manifest["scenes"])
    engines = engines or renderer.engines()
    precisions = precisions or ours.PRECISIONS
    if commit is None:
        commit, dirty = ours.git_sha(), ours.git_dirty()
        if isinstance(renderer, ours.Module):
            renderer.check_built_from(commit)
    else:
        dirty = False
    committed = ours.git_commit_date(commit)
    machine = ours.machine(renderer)
    rows = []
    for name in scenes:
        entry = manifest["scenes"][name]
        reference = exr.read(references.REFERENCES / f"{name}.exr")
        for engine in engines:
            for precision in precisions:
                row = {
                    "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                    "commit": commit,
                    "commit_date": committed,
                    "dirty": dirty,
                    "scene": name,
                    "engine": engine,
                    "precision": precision,
                    "width": entry["width"],
                    "height": entry["height"],
                    "spp": entry["spp"],
                    "shadows": entry["shadows"],
                    "renderer": "module" if isinstance(renderer, ours.Module) else "binary",
                    "reference_seconds": entry.get("seconds"),
                    "machine": machine,
                    **(extra or {}),
                }
                try:
                    runs = [
                        references.render_like(renderer, name, engine, precision, manifest) for _ in range(time_runs)
                    ]
                except RuntimeError as e:  # ours.Unsupported, or the render failed
                    row["note"] = str(e)
                    log(f"{commit[:10]} {name:13} {engine:12} {precision}: not recorded: {e}")
                else:
                    r = runs[-1]
                    m, _ = metrics.compare_channels(r.channels, reference)
                    seconds = statistics.median(x.seconds for x in runs)
                    row.update(render_seconds=round(seconds, 3), metrics=m, time_runs=time_runs)
                    if "wall_time" in r.stats:
                        row["wall_time"] = statistics.median(float(x.stats["wall_time"]) for x in runs)
                    log(f"{commit[:10]} {name:13} {engine:12} {precision}: {seconds:6.2f} s  PSNR {m['psnr']:.2f}")
                rows.append(row)
                if metrics_file is not None:
                    append_rows(metrics_file, [row])
    return rows


def append_rows(path, rows: list[dict]) -> None:
    """Appends rows as JSON lines, flushed and synced: a run killed mid-way leaves whole lines."""
    with Path(path).open("a") as f:
        f.write("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
        f.flush()
        os.fsync(f.fileno())


def read_rows(path=METRICS_FILE) -> list[dict]:
    """The rows of a metrics file (none if it does not exist; a torn last line of a killed run is skipped)."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows
