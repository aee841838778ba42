"""The metrics history in git order: series per scene x engine x precision x metric, steps and drift beyond
tolerance, the first commit where a figure moved, and the regression gate of HEAD against the newest record.

Commits are ordered by `git rev-list --topo-order` from HEAD (the order of the branch, not of the file's lines),
so a backfilled old commit takes its place in the past. Rows of commits that are not ancestors of HEAD (a
rebased-away branch), rows made from a dirty tree and rows without metrics (a render an older build could not
make) are set aside and counted, not plotted."""

import itertools
import subprocess
from dataclasses import dataclass
from pathlib import Path

from sphere_tools import metrics, ours

# How much worse a figure may get before it counts (same scene, engine and precision). Renders are
# deterministic, so two runs of one commit agree exactly; these only absorb changes too small to matter:
# 0.25 dB of PSNR, 0.001 of SSIM or mean FLIP, 0.05 percentage points of pixels, 0.002 of IoU.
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


def key(row) -> tuple:
    return row["scene"], row["engine"], row["precision"]


def git_order(head: str = "HEAD") -> list[str]:
    """Full hashes of `head` and its ancestors, oldest first."""
    cmd = ["git", "rev-list", "--topo-order", "--reverse", head]
    return subprocess.run(cmd, cwd=ours.REPO, capture_output=True, text=True, check=True).stdout.split()


@dataclass
class History:
    commits: list[str]  # recorded commits in git order
    series: dict  # key -> {commit: metrics}
    dates: dict  # commit -> commit date
    set_aside: dict  # reason -> count

    def values(self, k: tuple, metric: str) -> list[tuple[str, float]]:
        by_commit = self.series.get(k, {})
        return [(c, by_commit[c][metric]) for c in self.commits if c in by_commit and metric in by_commit[c]]


def build(rows: list[dict], order: list[str] | None = None) -> History:
    """The history of `rows` along `order` (default: HEAD's ancestors). The last row of a commit and key wins."""
    order = order if order is not None else git_order()
    position = {c: i for i, c in enumerate(order)}
    series: dict = {}
    dates: dict = {}
    aside = {"not an ancestor of HEAD": 0, "dirty tree": 0, "no metrics": 0}
    for r in rows:
        if r.get("dirty"):
            aside["dirty tree"] += 1
        elif "metrics" not in r:
            aside["no metrics"] += 1
        elif r["commit"] not in position:
            aside["not an ancestor of HEAD"] += 1
        else:
            series.setdefault(key(r), {})[r["commit"]] = r["metrics"]
            dates[r["commit"]] = r.get("commit_date") or r.get("date", "")
    commits = sorted({c for s in series.values() for c in s}, key=position.__getitem__)
    return History(commits, series, dates, {k: v for k, v in aside.items() if v})


def worse(metric: str, old: float, new: float) -> float:
    """How much worse `new` is than `old` (negative when better)."""
    return (old - new) if metrics.SCORED[metric] > 0 else (new - old)


@dataclass
class Problem:
    kind: str  # "step" or "drift"
    key: tuple
    metric: str
    commit: str  # where the figure is worse
    text: str


def problems(h: History, baseline: str | None = None) -> list[Problem]:
    """Steps and drift beyond TOLERANCE, for every series from `baseline` on (default: its first commit):

    - a *step*: a commit worse than the commit recorded before it;
    - *drift*: the newest commit worse than the best value of the series, as 0.1 dB lost on each of five
      commits would be (no step is beyond 0.25 dB, the newest is 0.5 dB below the best)."""
    found = []
    for k in sorted(h.series):
        for metric, tol in TOLERANCE.items():
            values = h.values(k, metric)
            if baseline is not None:
                cut = [i for i, (c, _) in enumerate(values) if c == baseline]
                values = values[cut[0] :] if cut else values
            if len(values) < 2:
                continue
            name = "/".join(k)
            for (c0, v0), (c1, v1) in itertools.pairwise(values):
                if worse(metric, v0, v1) > tol:
                    text = f"{v0:.6g} at {c0[:10]} -> {v1:.6g} at {c1[:10]}"
                    found.append(Problem("step", k, metric, c1, _line("step", name, metric, text, v0, v1, tol)))
            newest_c, newest_v = values[-1]
            best_c, best_v = max(values[:-1], key=lambda cv: worse(metric, cv[1], newest_v))
            if worse(metric, best_v, newest_v) > tol and best_c != values[-2][0]:
                text = f"{best_v:.6g} at {best_c[:10]} -> {newest_v:.6g} at {newest_c[:10]}"
                found.append(
                    Problem("drift", k, metric, newest_c, _line("drift", name, metric, text, best_v, newest_v, tol))
                )
    return found


def _line(kind, name, metric, text, old, new, tol) -> str:
    return f"{kind} {name} {metric}: {text} (worse by {worse(metric, old, new):.3g}, tolerance {tol})"


def first_moved(h: History, k: tuple, metric: str, since: str | None = None) -> dict | None:
    """The first recorded commit after `since` (default: the series' first) whose figure differs from `since`'s
    by more than the tolerance, better or worse: {commit, before (the last commit within tolerance), values}."""
    values = h.values(k, metric)
    if since is not None:
        cut = [i for i, (c, _) in enumerate(values) if c == since]
        if not cut:
            raise ValueError(f"{since[:10]} has no recorded {metric} for {'/'.join(k)}")
        values = values[cut[0] :]
    if not values:
        return None
    c0, v0 = values[0]
    previous = c0
    for c, v in values[1:]:
        if abs(v - v0) > TOLERANCE[metric]:
            return {"since": c0, "value_since": v0, "before": previous, "commit": c, "value": v}
        previous = c
    return None


def unrecorded_between(a: str, b: str, candidates: list[str]) -> list[str]:
    """Candidate (pixel-moving) commits after `a` up to and excluding `b`, in git order."""
    cmd = ["git", "rev-list", "--topo-order", "--reverse", f"{a}..{b}"]
    between = subprocess.run(cmd, cwd=ours.REPO, capture_output=True, text=True, check=True).stdout.split()[:-1]
    wanted = set(candidates)
    return [c for c in between if c in wanted]


def report(rows: list[dict], plot=None, baseline: str | None = None, log=print, order=None) -> int:
    """`history`: problems along git order (or `order`), exit 1 if the newest recorded commit has one; a plot if
    asked."""
    h = build(rows, order)
    for reason, n in h.set_aside.items():
        log(f"set aside: {n} rows ({reason})")
    if not h.commits:
        log("no recorded commit on this branch")
        return 0
    found = problems(h, baseline)
    newest = h.commits[-1]
    for p in found:
        log(("REGRESSION " if p.commit == newest else "past ") + p.text)
    if plot:
        plot_history(h, found, plot, baseline)
        log(f"wrote {plot}")
    current = [p for p in found if p.commit == newest]
    log(
        f"{len(h.commits)} recorded commits from {h.commits[0][:10]} to {newest[:10]}; "
        + (f"{len(current)} regressions at the newest" if current else "no regression at the newest")
    )
    return 1 if current else 0


def plot_history(h: History, found: list[Problem], path, baseline: str | None = None, metric: str = "psnr") -> None:
    """One panel per scene: `metric` relative to its value at `baseline` (default: each series' first commit),
    one line per engine and precision, problems marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x_of = {c: i for i, c in enumerate(h.commits)}
    scenes = sorted({k[0] for k in h.series})
    cols = 3
    rows = (len(scenes) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(15, 2.6 * rows), sharex=True, squeeze=False)
    flagged = {(p.key, p.commit) for p in found if p.metric == metric}
    for ax, scene in zip(axes.flat, scenes):
        for k in sorted(k for k in h.series if k[0] == scene):
            values = h.values(k, metric)
            base = dict(values).get(baseline, values[0][1]) if values else 0.0
            xs = [x_of[c] for c, _ in values]
            ys = [v - base for _, v in values]
            ax.plot(xs, ys, marker="o", ms=3, lw=1, label=f"{k[1]} {k[2]}")
            bad = [(x_of[c], v - base) for c, v in values if (k, c) in flagged]
            if bad:
                ax.scatter(*zip(*bad), color="red", marker="x", s=60, zorder=3)
        ax.set_title(scene, fontsize=9)
        ax.axhline(0, color="grey", lw=0.5)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="best")
    for ax in axes.flat[len(scenes) :]:
        ax.set_visible(False)
    ticks = list(range(0, len(h.commits), max(1, len(h.commits) // 12)))
    for ax in axes[-1]:
        ax.set_xticks(ticks, [f"{h.commits[i][:7]}\n{h.dates.get(h.commits[i], '')[:10]}" for i in ticks], fontsize=6)
    fig.suptitle(
        f"{metric} against the reference, change since {'the first commit' if baseline is None else baseline[:10]} (red x: a step or drift)"
    )
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def gate(renderer, rows: list[dict], scenes=None, engine=None, precision="f64", log=print) -> int:
    """HEAD's default render of every scene against the newest recorded commit's row (git order, clean, with
    metrics) for the same scene, engine and precision: exit 1 with the figure, both values and that commit when
    HEAD is worse beyond TOLERANCE."""
    from sphere_tools import exr, references

    h = build(rows)
    manifest = references.load_manifest()
    engine = engine or renderer.engines()[0]
    failures, compared = [], 0
    for name in scenes or sorted(manifest["scenes"]):
        k = (name, engine, precision)
        recorded = [c for c in h.commits if c in h.series.get(k, {})]
        if not recorded:
            log(f"gate {'/'.join(k)}: no recorded commit to compare with")
            continue
        newest = recorded[-1]
        r = references.render_like(renderer, name, engine, precision, manifest)
        m, _ = metrics.compare_channels(r.channels, exr.read(references.REFERENCES / f"{name}.exr"))
        compared += 1
        for metric, tol in TOLERANCE.items():
            old, new = h.series[k][newest][metric], m[metric]
            if worse(metric, old, new) > tol:
                failures.append(
                    f"{'/'.join(k)} {metric}: {old:.6g} at {newest[:10]} (recorded) -> {new:.6g} now "
                    f"(worse by {worse(metric, old, new):.3g}, tolerance {tol})"
                )
    for line in failures:
        log(f"REGRESSION {line}")
    log(f"gate: {compared} scenes compared with their newest records, {len(failures)} figures worse")
    return 1 if failures else 0
