"""Run time against error: `sweep` renders scenes over a grid of settings (engine x culling x precision x stepping
mode x epsilon x maximum steps x samples per pixel), times each by its own wall time (the `sphere` module's or `sphere render --stats-json`'s; median of interleaved
repetitions: every configuration once per round, so drift of the machine spreads over all of them), scores each
image against the scene's Mitsuba reference (FLIP, PSNR, least silhouette IoU), marks the Pareto front of time
against FLIP per scene, and writes a CSV and a plot.

The default settings (simd, the scene's own epsilon and step budget, `floor` stepping, the reference's spp) are
marked in the table; `on_front` says whether a configuration is on the front, and `near_front` whether it is
within the timing noise of it (no front point is both faster by more than the noise and at least as accurate). The
noise is measured in the same run, as the spread of times among configurations that do the same work."""

import csv
import hashlib
import itertools
import json
import os
import statistics
from dataclasses import asdict, dataclass
from pathlib import Path

from sphere_tools import exr, metrics, ours, references
from sphere_tools.errors import UserError

DEFAULT_STEPPING = "floor"
DEFAULT_ENGINE = "simd"
DEFAULT_CULLING = "bounded"
# Only the simd engine culls; the others get this in the culling column.
NO_CULLING = "-"

# The timing noise when no two configurations of a sweep do the same work (see `noise_band`): repeated medians of
# the same render on this machine vary by a few percent (docs/benchmarks.md).
NOISE = 0.05


@dataclass(frozen=True)
class Config:
    scene: str
    engine: str
    culling: str
    precision: str
    stepping: str
    epsilon: float
    max_steps: int
    spp: int


@dataclass
class Row:
    config: Config
    seconds: float  # median render time
    runs: int
    flip: float
    psnr: float
    iou_min: float
    frac_gt1: float
    steps: int
    stalls: int
    default: bool = False
    on_front: bool = False
    near_front: bool = False
    machine: str = ""  # where the scene's block ran: its times are compared only with each other

    def flat(self) -> dict:
        d = asdict(self.config)
        d.update({k: v for k, v in asdict(self).items() if k != "config"})
        return d


def render(renderer, scene_path: Path, entry: dict, c: Config, threads: int | None) -> ours.Rendered:
    """One configuration of a sweep, with the renderer of `ours.backend()` (the module in this process, or a
    binary); its stats carry the render's own wall time (to the microsecond), steps and stalls."""
    return renderer.render(
        scene_path,
        size=(entry["width"], entry["height"]),
        spp=c.spp,
        shadows=entry["shadows"],
        engine=c.engine,
        precision=c.precision,
        culling=None if c.culling == NO_CULLING else c.culling,
        stepping=c.stepping,
        epsilon=c.epsilon,
        max_steps=c.max_steps,
        threads=threads,
    )


def same_work(rows: list[Row]) -> list[list[Row]]:
    """Groups of two or more rows that do the same work: one scene, engine, precision, epsilon, step budget and spp,
    the same march and stall counts, and the same image (equal FLIP and PSNR). Stepping modes whose mitigations do
    not act at a setting (`plain`, `floor` and `min-step` in f64 at the default epsilon) fall into one group, so the
    spread of their times is the noise of the run."""
    groups: dict[tuple, list[Row]] = {}
    for r in rows:
        groups.setdefault(_work(r), []).append(r)
    return [g for g in groups.values() if len(g) > 1]


def _work(r: Row) -> tuple:
    """What identifies the work a row did (see `same_work`)."""
    c = r.config
    return (c.scene, c.engine, c.culling, c.precision, c.epsilon, c.max_steps, c.spp, r.steps, r.stalls, r.flip, r.psnr)


def noise_band(rows: list[Row]) -> tuple[float, str]:
    """The timing noise of this run: the median, over the groups of configurations that do the same work, of each
    group's spread (slowest over fastest median time, less 1), with the count and the largest. The median, not
    the largest: renders of a tenth of a second spread by a third on this machine, and the largest would call
    any gain noise. `NOISE` when no two configurations do the same work."""
    spreads = []
    for g in same_work(rows):
        times = [r.seconds for r in g]
        spreads.append(max(times) / min(times) - 1)
    if not spreads:
        return NOISE, "no two configurations do the same work: the fixed band"
    band = statistics.median(spreads)
    return band, f"median spread of {len(spreads)} groups doing the same work; largest {max(spreads):.1%}"


def _front(rows: list[Row]) -> list[Row]:
    """The rows no other row beats on both time and FLIP (smaller is better on both)."""
    return [
        r
        for r in rows
        if not any(
            q is not r and q.seconds <= r.seconds and q.flip <= r.flip and (q.seconds < r.seconds or q.flip < r.flip)
            for q in rows
        )
    ]


def pareto(rows: list[Row], noise: float = NOISE) -> None:
    """Marks, per scene, the rows on the front of (time, FLIP) over every configuration (`on_front`, the plot's
    line), and per scene and precision those within `noise` of that precision's front (`near_front`): no front
    point is both faster by more than that factor and at least as accurate. The verdict on a default is taken
    within its precision, which the user chooses (the CLI's default is f64); `summary` also says when the other
    precision beats it."""
    # Per scene and machine: times from two machines are never compared.
    for scene, machine in {(r.config.scene, r.machine) for r in rows}:
        mine = [r for r in rows if r.config.scene == scene and r.machine == machine]
        for r in _front(mine):
            r.on_front = True
        for precision in {r.config.precision for r in mine}:
            same = [r for r in mine if r.config.precision == precision]
            front = _front(same)
            for r in same:
                # A point doing the same work (another name for the same computation) does not beat r: their
                # difference in time is noise by construction.
                r.near_front = r in front or not any(
                    q.seconds < r.seconds * (1 - noise) and q.flip <= r.flip and _work(q) != _work(r) for q in front
                )


def equal_error_speedups(rows: list[Row]) -> list[str]:
    """Per scene and engine, what f32 buys over f64 at equal error: the f64 default's time over that of the fastest
    f32 configuration at most as far from the reference (FLIP), and over the f32 default's, with both FLIPs."""
    lines = []
    for scene, engine in sorted({(r.config.scene, r.config.engine) for r in rows}):
        mine = [r for r in rows if r.config.scene == scene and r.config.engine == engine]
        base = [r for r in mine if r.default and r.config.precision == "f64"]
        if not base:
            continue
        (b,) = base
        f32 = [r for r in mine if r.config.precision == "f32"]
        head = f"{scene} {engine}: f64 default {b.seconds:.4f} s, FLIP {b.flip:.5f}"
        for d in (r for r in f32 if r.default):
            head += f"; f32 default {b.seconds / d.seconds:.2f}x faster, FLIP {d.flip:.5f}"
        good = [r for r in f32 if r.flip <= b.flip]
        if good:
            f = min(good, key=lambda r: r.seconds)
            c = f.config
            head += (
                f"; at equal error (FLIP <= f64's) f32 is {b.seconds / f.seconds:.2f}x faster"
                f" ({c.stepping}, culling {c.culling}, eps {c.epsilon:g}, max steps {c.max_steps}, spp {c.spp}:"
                f" {f.seconds:.4f} s, FLIP {f.flip:.5f})"
            )
        else:
            head += "; no f32 configuration is as close to the reference"
        lines.append(head)
    return lines


def sweep(
    scenes: list[str],
    engines: list[str],
    cullings: list[str],
    precisions: list[str],
    steppings: list[str],
    epsilons: list[float] | None,
    max_steps: list[int] | None,
    spps: list[int] | None,
    reps: int = 3,
    threads: int | None = None,
    log=print,
    renderer=None,
    workers: int | None = None,
    scheduler: str | None = None,
    parts: Path | None = None,
) -> list[Row]:
    """Renders every configuration `reps` times, interleaved, and scores the last image of each, with `renderer`
    (default `ours.backend()`). The rows are not yet judged: `pareto` marks the front, with the noise band of
    `noise_band`.

    The unit of work is one scene's block: all of its configurations in interleaved rounds, on one machine, so
    that the times compared with each other are taken side by side. Blocks run here, or on a Dask cluster
    (`workers` local processes, or the cluster at `scheduler`; cluster.py). Each finished block is appended to
    `parts` (JSON lines, flushed and synced) as it comes, and a rerun with the same `parts` skips the blocks
    already there with the same grid and renderer, so an interrupted sweep resumes.

    On a running cluster (`scheduler`) the renderer is the binary, which is shipped to workers that lack it:
    the module in this process's environment cannot be sent (the workers' own may be another build)."""
    renderer = renderer or ours.backend()
    if scheduler and isinstance(renderer, ours.Module):
        ours.build()
        renderer = ours.Binary(ours.binary())
        log(f"cluster at {scheduler}: rendering with {renderer} (shipped to workers that lack it)")
    manifest = references.load_manifest()
    blocks = {}
    defaults = set()
    for name in scenes:
        if name not in manifest["scenes"]:
            raise UserError(f"no reference for scene '{name}' (known: {', '.join(sorted(manifest['scenes']))})")
        entry = manifest["scenes"][name]
        own = _own_settings(renderer, references.REPO / entry["scene"])
        pairs = [(e, k) for e in engines for k in (cullings if e == DEFAULT_ENGINE else [NO_CULLING])]
        configs = [
            Config(name, e, k, p, s, eps, n, spp)
            for (e, k), p, s, eps, n, spp in itertools.product(
                pairs,
                precisions,
                steppings,
                epsilons or [own["epsilon"]],
                max_steps or [own["max_steps"]],
                spps or [entry["spp"]],
            )
        ]
        blocks[name] = configs
        defaults |= {
            Config(
                name,
                DEFAULT_ENGINE,
                DEFAULT_CULLING,
                p,
                DEFAULT_STEPPING,
                own["epsilon"],
                own["max_steps"],
                entry["spp"],
            )
            for p in precisions
        }
    spec = renderer.spec()
    keys = {name: _block_key(spec, configs, reps, threads) for name, configs in blocks.items()}
    done = _read_parts(parts) if parts else {}
    results = {name: done[keys[name]] for name in blocks if keys[name] in done}
    if results:
        log(f"resuming: {len(results)} of {len(blocks)} scene blocks already in {parts}")
    todo = [(keys[n], run_block, (spec, blocks[n], reps, threads)) for n in blocks if n not in results]
    by_key = {keys[n]: n for n in blocks}
    if workers or scheduler:
        from sphere_tools import cluster

        ship = renderer.path if isinstance(renderer, ours.Binary) else None
        finished = cluster.run(todo, workers=workers, scheduler=scheduler, log=log, ship=ship)
    else:
        finished = ((key, fn(*args)) for key, fn, args in todo)
    for key, block in finished:
        name = by_key[key]
        results[name] = block
        if parts:
            _append_part(parts, key, name, block)
        log(f"{name}: {len(block)} configurations x {reps} rounds on {block[0]['machine']['host']}")
    rows = []
    for name in blocks:
        for d in results[name]:
            c = Config(**d["config"])
            m = d["machine"]
            figures = {k: v for k, v in d.items() if k not in ("config", "machine")}
            rows.append(
                Row(
                    config=c,
                    **figures,
                    default=c in defaults,
                    machine=f"{m['cpu']} x{m['cores']} {m.get('isa', '')} {m['host']}",
                )
            )
    return rows


def run_block(spec, configs: list[Config], reps: int, threads: int | None) -> list[dict]:
    """One scene's configurations, `reps` interleaved rounds, scored: the rows as plain dicts (what a worker
    sends back), each with the machine it ran on."""
    renderer = ours.from_spec(spec)
    manifest = references.load_manifest()
    scene = configs[0].scene
    entry = manifest["scenes"][scene]
    reference = exr.read(references.REFERENCES / f"{scene}.exr")
    machine = ours.machine(renderer)
    times: dict[Config, list[float]] = {c: [] for c in configs}
    last: dict[Config, dict] = {}
    for rep in range(reps):
        for c in configs:
            r = render(renderer, references.REPO / entry["scene"], entry, c, threads)
            times[c].append(float(r.stats["wall_time"]))
            if rep == reps - 1:
                m, _ = metrics.compare_channels(r.channels, reference)
                last[c] = {"steps": int(r.stats["steps"]), "stalls": int(r.stats["stalls"]), **m}
    return [
        {
            "config": asdict(c),
            "seconds": statistics.median(times[c]),
            "runs": len(times[c]),
            "flip": last[c]["flip"],
            "psnr": last[c]["psnr"],
            "iou_min": last[c]["iou_min"],
            "frac_gt1": last[c]["frac_gt1"],
            "steps": last[c]["steps"],
            "stalls": last[c]["stalls"],
            "machine": machine,
        }
        for c in configs
    ]


def _block_key(spec, configs, reps, threads) -> str:
    """What identifies a block's work: the renderer, the configurations, the rounds and threads."""
    text = json.dumps([list(spec), [asdict(c) for c in configs], reps, threads], sort_keys=True)
    return "sweep-" + hashlib.sha256(text.encode()).hexdigest()[:20]


def _read_parts(path: Path) -> dict:
    """Blocks already finished: key -> rows. A torn last line (a run killed while writing) is ignored."""
    done = {}
    if Path(path).exists():
        for line in Path(path).read_text().splitlines():
            try:
                part = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[part["key"]] = part["rows"]
    return done


def _append_part(path: Path, key: str, scene: str, rows: list[dict]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps({"key": key, "scene": scene, "rows": rows}) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _own_settings(renderer, scene_path: Path) -> dict:
    """The epsilon and step budget a scene renders with by default (`sphere info --json`)."""
    s = renderer.info(scene_path)["settings"]
    return {"epsilon": float(s["epsilon"]), "max_steps": int(s["max_steps"])}


def read_csv(path: Path) -> list[Row]:
    """Rows as `write_csv` wrote them, for judging or plotting a sweep again without rendering it again."""
    rows = []
    with open(path, newline="") as f:
        for d in csv.DictReader(f):
            c = Config(
                d["scene"],
                d["engine"],
                d["culling"],
                d["precision"],
                d["stepping"],
                float(d["epsilon"]),
                int(d["max_steps"]),
                int(d["spp"]),
            )
            rows.append(
                Row(
                    config=c,
                    seconds=float(d["seconds"]),
                    runs=int(d["runs"]),
                    flip=float(d["flip"]),
                    psnr=float(d["psnr"]),
                    iou_min=float(d["iou_min"]),
                    frac_gt1=float(d["frac_gt1"]),
                    steps=int(d["steps"]),
                    stalls=int(d["stalls"]),
                    default=d["default"] == "True",
                    machine=d.get("machine", ""),
                )
            )
    return rows


def write_csv(rows: list[Row], path: Path) -> None:
    """Atomically: a temporary file beside `path`, renamed over it, so no reader sees half a table."""
    path.parent.mkdir(parents=True, exist_ok=True)
    flat = [r.flat() for r in rows]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(flat[0]))
        w.writeheader()
        w.writerows(flat)
    tmp.replace(path)


def plot(rows: list[Row], path: Path) -> None:
    """Per scene, FLIP against median time (both log), the front as a line, the defaults circled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = sorted({r.config.scene for r in rows})
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 5), squeeze=False)
    # Colour: stepping mode; marker: precision; filled: the default culling, hollow: any other.
    colours = {name: f"C{i}" for i, name in enumerate(sorted({r.config.stepping for r in rows}))}
    markers = {"f32": "o", "f64": "s"}
    for ax, scene in zip(axes[0], scenes, strict=True):
        mine = [r for r in rows if r.config.scene == scene]
        for r in mine:
            c = r.config
            filled = c.culling in (DEFAULT_CULLING, NO_CULLING)
            label = f"{c.precision} {c.stepping}" + ("" if filled else f", {c.culling} culling")
            colour = colours[c.stepping]
            ax.scatter(
                r.seconds,
                r.flip,
                marker=markers.get(c.precision, "^"),
                s=22,
                alpha=0.8,
                label=label,
                facecolors=colour if filled else "none",
                edgecolors=colour,
            )
        front = sorted((r for r in mine if r.on_front), key=lambda r: r.seconds)
        ax.plot([r.seconds for r in front], [r.flip for r in front], "k-", lw=1, label="Pareto front")
        for r in mine:
            if r.default:
                ax.scatter(r.seconds, r.flip, s=140, facecolors="none", edgecolors="k", lw=1.5)
                ax.annotate(
                    f"default {r.config.precision}",
                    (r.seconds, r.flip),
                    fontsize=8,
                    xytext=(6, 6),
                    textcoords="offset points",
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("median render time (s)")
        ax.set_ylabel("mean FLIP against the reference")
        ax.set_title(scene)
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        ax.legend(unique.values(), unique.keys(), fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(rows: list[Row], noise: float = NOISE) -> list[str]:
    """One line per default configuration: on the front (of all configurations), within `noise` of its precision's
    front, or not (with the point of that precision beating it); and whether a configuration of another precision
    beats it by more than the noise."""
    lines = []
    for r in rows:
        if not r.default:
            continue
        c = r.config
        head = f"{c.scene} default {c.precision}: {r.seconds:.4f} s, FLIP {r.flip:.5f}"
        mine = [q for q in rows if q.config.scene == c.scene and q.config.precision == c.precision]
        if r.on_front:
            line = f"{head}: on the Pareto front"
        elif r.near_front:
            line = f"{head}: within {noise:.1%} of the {c.precision} front's time"
        else:
            beats = min((q for q in _front(mine) if q.flip <= r.flip and _work(q) != _work(r)), key=lambda q: q.seconds)
            line = f"{head}: NOT on the {c.precision} front; {beats.config} takes {beats.seconds:.4f} s, FLIP {beats.flip:.5f}"
        others = [
            q
            for q in rows
            if q.config.scene == c.scene
            and q.config.precision != c.precision
            and q.seconds < r.seconds * (1 - noise)
            and q.flip <= r.flip
        ]
        if others:
            q = min(others, key=lambda q: q.seconds)
            line += f"; beaten in {q.config.precision} by {q.config} ({q.seconds:.4f} s, FLIP {q.flip:.5f})"
        lines.append(line)
    return lines
