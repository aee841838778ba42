"""Metrics over commits: `track` appends one JSON line per (commit, scene, engine, precision) to
reference/metrics.jsonl; `history` plots them and flags a regression of the newest commit."""

import datetime
import json
from pathlib import Path

from sphere_tools import exr, metrics, ours, references

METRICS_FILE = references.REFERENCES / "metrics.jsonl"

# What counts as a regression in `history`: the newest commit's figure is worse than the previous commit's by
# more than this (same scene, engine and precision). Render differences between two runs of the same commit are
# zero (the renders are deterministic), so these only absorb changes too small to matter: 0.25 dB of PSNR,
# 0.001 of SSIM or mean FLIP, 0.05 percentage points of pixels, 0.002 of IoU.
TOLERANCE = {
    "psnr": 0.25,
    "interior_psnr": 0.25,
    "ssim": 0.001,
    "flip": 0.001,
    "frac_gt1": 0.0005,
    "frac_gt8": 0.0005,
    "interior_frac_gt8": 0.0005,
    "iou_min": 0.002,
}


def track(
    scenes=None, engines=None, precisions=None, log=print, metrics_file=METRICS_FILE, renderer=None
) -> list[dict]:
    """Renders every scene with a reference in every engine and precision with `renderer` (default
    `ours.backend()`: the module in this process, or SPHERE_BIN), scores it and appends a row per render."""
    renderer = renderer or ours.backend()
    manifest = references.load_manifest()
    scenes = scenes or sorted(manifest["scenes"])
    engines = engines or renderer.engines()
    precisions = precisions or ours.PRECISIONS
    commit, dirty = ours.git_sha(), ours.git_dirty()
    if isinstance(renderer, ours.Module):
        renderer.check_built_from(commit)
    rows = []
    for name in scenes:
        entry = manifest["scenes"][name]
        reference = exr.read(references.REFERENCES / f"{name}.exr")
        for engine in engines:
            for precision in precisions:
                r = renderer.render(
                    references.REPO / entry["scene"],
                    size=(entry["width"], entry["height"]),
                    spp=entry["spp"],
                    shadows=entry["shadows"],
                    engine=engine,
                    precision=precision,
                )
                seconds = r.seconds
                m, _ = metrics.compare_channels(r.channels, reference)
                row = {
                    "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                    "commit": commit,
                    "dirty": dirty,
                    "scene": name,
                    "engine": engine,
                    "precision": precision,
                    "width": entry["width"],
                    "height": entry["height"],
                    "spp": entry["spp"],
                    "shadows": entry["shadows"],
                    "render_seconds": round(seconds, 3),
                    "renderer": "module" if isinstance(renderer, ours.Module) else "binary",
                    "reference_seconds": entry.get("seconds"),
                    "metrics": m,
                }
                rows.append(row)
                with metrics_file.open("a") as f:
                    f.write(json.dumps(row, sort_keys=True) + "\n")
                log(f"{commit[:10]} {name:13} {engine:12} {precision}: {seconds:6.2f} s  PSNR {m['psnr']:.2f}")
    return rows


def _key(row) -> tuple:
    return row["scene"], row["engine"], row["precision"]


def regressions(rows: list[dict]) -> list[str]:
    """Figures of the newest commit worse than the previous commit's beyond TOLERANCE."""
    commits = list(dict.fromkeys(r["commit"] for r in rows))
    if len(commits) < 2:
        return []
    newest, previous = commits[-1], commits[-2]
    last = {}
    for r in rows:
        last[(r["commit"], *_key(r))] = r
    problems = []
    for (commit, *key), row in sorted(last.items()):
        before = last.get((previous, *key))
        if commit != newest or before is None:
            continue
        for name, tol in TOLERANCE.items():
            new, old = row["metrics"].get(name), before["metrics"].get(name)
            if new is None or old is None:
                continue
            worse = (old - new) if metrics.SCORED[name] > 0 else (new - old)
            if worse > tol:
                problems.append(
                    f"{'/'.join(key)}: {name} {old:.6g} at {previous[:10]} -> {new:.6g} at {newest[:10]} "
                    f"(worse by {worse:.3g}, tolerance {tol})"
                )
    return problems


def history(metrics_file: Path, plot: Path, log=print) -> int:
    rows = [json.loads(line) for line in metrics_file.read_text().splitlines() if line.strip()]
    if not rows:
        log(f"{metrics_file}: no rows")
        return 0
    plot_history(rows, plot)
    log(f"wrote {plot}")
    problems = regressions(rows)
    commits = list(dict.fromkeys(r["commit"] for r in rows))
    if len(commits) < 2:
        log(f"one commit ({commits[0][:10]}) on record: nothing to compare yet")
    for line in problems:
        log(f"REGRESSION {line}")
    if not problems and len(commits) >= 2:
        log(f"no regression of {commits[-1][:10]} against {commits[-2][:10]}")
    return 1 if problems else 0


def plot_history(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    commits = list(dict.fromkeys(r["commit"] for r in rows))
    x_of = {c: i for i, c in enumerate(commits)}
    names = list(TOLERANCE)
    fig, axes = plt.subplots(len(names), 1, figsize=(11, 2.2 * len(names)), sharex=True)
    series = {}
    for r in rows:
        series.setdefault(_key(r), {})[r["commit"]] = r["metrics"]
    for ax, name in zip(axes, names):
        for key, by_commit in sorted(series.items()):
            xs = [x_of[c] for c in commits if c in by_commit]
            ys = [by_commit[c][name] for c in commits if c in by_commit]
            main = key[1] == "baseline" and key[2] == "f64"
            ax.plot(
                xs, ys, marker="o", lw=1.5 if main else 0.5, alpha=1.0 if main else 0.4, label=key[0] if main else None
            )
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="best")
    axes[-1].set_xticks(range(len(commits)), [c[:8] for c in commits], rotation=45, fontsize=7)
    fig.suptitle("sphere vs reference over commits (thick: baseline f64; thin: other engines and precisions)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
