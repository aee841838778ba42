"""`dashboard`: the metrics history as a static HTML site, readable from a file server with no script.

index.html has one panel per scene for PSNR, each line one engine and precision, relative to a chosen baseline
commit (default: the first recorded), commits in git order with SHA and date on the axis, steps and drift of
history.py marked in red; flip.html, ssim.html, ... the same for the other tracked figures; times.html the render
times (one run each on a shared machine: noisy, read trends only, never a single step). Every point is a link to
its commit's page, commits/SHA.html: that commit's figures for every scene, engine and precision, the change
from the baseline, and the notes of renders its build could not make. The panels are SVG drawn by matplotlib,
inlined, so a browser draws them without fetching anything else."""

import html
import io
from pathlib import Path

from sphere_tools import history

METRICS = ["psnr", "flip", "ssim", "frac_gt1", "iou_min", "interior_psnr"]
PAGES = {m: ("index.html" if m == "psnr" else f"{m}.html") for m in METRICS}
STYLE = """body{font-family:sans-serif;margin:1.5em;color:#222}nav a{margin-right:1em}
.panels{display:flex;flex-wrap:wrap;gap:8px}.panel svg{width:460px;height:auto}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
.bad{color:#c00}.note{color:#666;font-size:13px}"""


def write(rows: list[dict], out: Path, baseline: str | None = None, order=None, link=None) -> Path:
    """Writes the site into `out` (replacing what a previous run wrote there) and returns index.html.
    `link(commit)` may give an outside URL for a commit (its page in a forge), shown on the commit pages."""
    h = history.build(rows, order)
    if baseline is not None and baseline not in h.commits:
        raise ValueError(f"baseline {baseline[:10]} has no rows on this branch")
    out = Path(out)
    (out / "commits").mkdir(parents=True, exist_ok=True)
    for old in list(out.glob("*.html")) + list((out / "commits").glob("*.html")):
        old.unlink()
    found = history.problems(h, baseline)
    for metric, page in PAGES.items():
        panels = [_panel(h, scene, metric, baseline, found) for scene in _scenes(h)]
        body = _problems_html(found, metric, h) + '<div class="panels">' + "".join(panels) + "</div>"
        title = f"{metric} against the reference, change since {_since(h, baseline)}"
        (out / page).write_text(_page(title, body, depth=0))
    seconds = _times(rows, h)
    times = [_panel(h, scene, "seconds", None, [], times=seconds) for scene in _scenes(h)]
    note = (
        '<p class="note">One render per commit and scene on a shared 2-core machine (the machine is in each row): '
        "noisy; read trends, not single steps. Times of the render itself where the build reports them "
        "(--stats-json), else of the whole process.</p>"
    )
    (out / "times.html").write_text(
        _page("render time over commits", note + '<div class="panels">' + "".join(times) + "</div>", 0)
    )
    for commit in h.commits:
        (out / "commits" / f"{commit}.html").write_text(_commit_page(h, rows, commit, baseline, link))
    return out / "index.html"


def _scenes(h) -> list[str]:
    return sorted({k[0] for k in h.series})


def _since(h, baseline) -> str:
    c = baseline or h.commits[0]
    return f"{c[:10]} ({h.dates.get(c, '')[:10]})"


def _times(rows: list[dict], h) -> dict:
    """key -> {commit: seconds}: the render's own wall time where recorded, else the call's."""
    out: dict = {}
    wanted = set(h.commits)
    for r in rows:
        if r.get("dirty") or "metrics" not in r or r["commit"] not in wanted:
            continue
        seconds = r.get("wall_time", r.get("render_seconds"))
        if seconds is not None:
            out.setdefault(history.key(r), {})[r["commit"]] = float(seconds)
    return out


def _panel(h, scene, metric, baseline, found, times=None) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x_of = {c: i for i, c in enumerate(h.commits)}
    fig, ax = plt.subplots(figsize=(6.2, 3.2))
    flagged = {(p.key, p.commit) for p in found if p.metric == metric}
    if metric == "seconds":
        series = {k: sorted(v.items(), key=lambda cv: x_of[cv[0]]) for k, v in times.items() if k[0] == scene}
    else:
        series = {k: h.values(k, metric) for k in h.series if k[0] == scene}
    for k in sorted(series):
        values = series[k]
        if not values:
            continue
        base = 0.0
        if metric != "seconds":
            base = dict(values).get(baseline, values[0][1]) if baseline else values[0][1]
        xs = [x_of[c] for c, _ in values]
        ys = [v - base for _, v in values]
        (line,) = ax.plot(xs, ys, lw=1, label=f"{k[1]} {k[2]}")
        points = ax.scatter(xs, ys, s=14, color=line.get_color(), zorder=3)
        points.set_urls([f"commits/{c}.html#{'-'.join(k)}" for c, _ in values])
        bad = [(x_of[c], v - base) for c, v in values if (k, c) in flagged]
        if bad:
            ax.scatter(*zip(*bad), color="red", marker="x", s=110, linewidths=2.5, zorder=4)
    ax.set_title(scene, fontsize=10)
    unit = {"seconds": "s", "psnr": "dB", "interior_psnr": "dB"}.get(metric, "")
    ax.set_ylabel(f"{metric} {'' if metric == 'seconds' else 'change'} {unit}".strip(), fontsize=8)
    if metric != "seconds":
        ax.axhline(0, color="grey", lw=0.5)
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize=6, loc="best")
    n = len(h.commits)
    ticks = list(range(0, n, max(1, n // 8)))
    ax.set_xticks(ticks, [f"{h.commits[i][:7]}\n{h.dates.get(h.commits[i], '')[5:10]}" for i in ticks], fontsize=6)
    ax.tick_params(axis="y", labelsize=7)
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    svg = buf.getvalue()
    svg = svg[svg.index("<svg") :]
    return f'<div class="panel" data-scene="{html.escape(scene)}">{svg}</div>'


def _problems_html(found, metric, h) -> str:
    mine = [p for p in found if p.metric == metric]
    if not mine:
        return f"<p>No step or drift of {metric} beyond its tolerance ({history.TOLERANCE[metric]}).</p>"
    newest = h.commits[-1]
    items = "".join(f'<li class="{"bad" if p.commit == newest else ""}">{html.escape(p.text)}</li>' for p in mine)
    return f"<p>Steps and drift beyond the tolerance ({history.TOLERANCE[metric]}; red: at the newest commit):</p><ul>{items}</ul>"


def _commit_page(h, rows, commit, baseline, link) -> str:
    base = baseline or h.commits[0]
    own = [r for r in rows if r["commit"] == commit and not r.get("dirty")]
    head = ["scene", "engine", "precision", *METRICS, f"psnr change since {base[:10]}"]
    lines = []
    for r in sorted(own, key=history.key):
        anchor = "-".join(history.key(r))
        cells = [f"<td>{html.escape(x)}</td>" for x in history.key(r)]
        if "metrics" not in r:
            cells.append(f'<td colspan="{len(METRICS) + 1}" class="note">{html.escape(r.get("note", ""))}</td>')
        else:
            cells += [f"<td>{r['metrics'][m]:.6g}</td>" for m in METRICS]
            before = h.series.get(history.key(r), {}).get(base)
            cells.append(f"<td>{r['metrics']['psnr'] - before['psnr']:+.4f}</td>" if before else "<td>-</td>")
        lines.append(f'<tr id="{anchor}">' + "".join(cells) + "</tr>")
    i = h.commits.index(commit)
    nav = " ".join(
        f'<a href="{c}.html">{label} {c[:10]}</a>'
        for label, c in (
            ("previous", h.commits[i - 1] if i else None),
            ("next", h.commits[i + 1] if i + 1 < len(h.commits) else None),
        )
        if c
    )
    outside = f' (<a href="{html.escape(link(commit))}">the commit</a>)' if link else ""
    body = (
        f"<p>{commit} of {h.dates.get(commit, '')}{outside}; {nav}</p>"
        f"<table><tr>{''.join(f'<th>{x}</th>' for x in head)}</tr>{''.join(lines)}</table>"
    )
    return _page(f"commit {commit[:10]}", body, depth=1)


def _page(title: str, body: str, depth: int) -> str:
    up = "../" * depth
    nav = (
        " ".join(f'<a href="{up}{page}">{m}</a>' for m, page in PAGES.items()) + f' <a href="{up}times.html">times</a>'
    )
    return (
        f'<!doctype html><html><head><meta charset="utf-8"><title>sphere: {html.escape(title)}</title>'
        f"<style>{STYLE}</style></head><body><h1>sphere: {html.escape(title)}</h1><nav>{nav}</nav>{body}</body></html>\n"
    )
