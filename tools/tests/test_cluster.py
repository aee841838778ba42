"""Sweeps on Dask (cluster.py): rows computed on workers equal a serial run's to the bit, one scene's block runs on
one machine and says which, an interrupted run resumes, and a worker killed mid-run costs nothing but time."""

import json
import os
import signal
from pathlib import Path

import pytest

from sphere_tools import ours, sweep

TOOLS = Path(__file__).resolve().parents[1]
GRID = {
    "engines": ["simd"],
    "cullings": ["bounded"],
    "precisions": ["f32", "f64"],
    "steppings": ["floor", "naive"],
    "epsilons": [1e-3, 1e-4],
    "max_steps": None,
    "spps": [1],
}


def _scores(rows):
    return sorted(
        (
            r.config.scene,
            r.config.precision,
            r.config.stepping,
            r.config.epsilon,
            r.flip,
            r.psnr,
            r.iou_min,
            r.frac_gt1,
            r.steps,
            r.stalls,
            r.default,
        )
        for r in rows
    )


@pytest.fixture
def local_cluster():
    from distributed import Client, LocalCluster

    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TOOLS), os.environ.get("PYTHONPATH", "")) if p)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
    client = Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


def test_workers_compute_the_serial_rows_to_the_bit(sphere_bin, tmp_path):
    renderer = ours.Binary(sphere_bin)
    scenes = ["sphere", "plane"]
    serial = sweep.sweep(scenes, **GRID, reps=1, log=lambda _: None, renderer=renderer)
    parts = tmp_path / "s.parts.jsonl"
    lines = []
    parallel = sweep.sweep(scenes, **GRID, reps=1, log=lines.append, renderer=renderer, workers=2, parts=parts)
    assert _scores(parallel) == _scores(serial) and len(parallel) == 2 * 8
    assert all(r.machine and r.machine == parallel[0].machine for r in parallel)  # one machine here
    assert "cluster: 2 local worker processes" in lines
    # A rerun finds both blocks done and renders nothing.
    lines = []
    again = sweep.sweep(scenes, **GRID, reps=1, log=lines.append, renderer=renderer, workers=2, parts=parts)
    assert _scores(again) == _scores(serial)
    assert any("resuming: 2 of 2 scene blocks" in line for line in lines) and not any("cluster:" in x for x in lines)
    # Another grid is other work: nothing of it is taken from the file.
    other = dict(GRID, epsilons=[1e-2])
    lines = []
    sweep.sweep(["sphere"], **other, reps=1, log=lines.append, renderer=renderer, parts=parts)
    assert not any("resuming" in line for line in lines)


def test_a_worker_killed_mid_run_costs_nothing_but_time(sphere_bin, tmp_path, local_cluster):
    cluster, client = local_cluster
    renderer = ours.Binary(sphere_bin)
    scenes = ["sphere", "plane", "torus", "box"]
    pids = list(client.run(os.getpid).values())
    killed = []

    def log(line):
        if line.endswith(tuple(f"on {h}" for h in [ours.machine()["host"]])) and not killed:
            os.kill(pids[0], signal.SIGKILL)  # one block is done; the others are running or queued
            killed.append(pids[0])

    parts = tmp_path / "k.parts.jsonl"
    rows = sweep.sweep(
        scenes, **GRID, reps=3, log=log, renderer=renderer, scheduler=cluster.scheduler_address, parts=parts
    )
    assert killed and killed[0] not in client.run(os.getpid).values()  # gone (its nanny started another)
    assert sorted({r.config.scene for r in rows}) == sorted(scenes) and len(rows) == 4 * 8
    assert len({(r.config.scene, r.config.precision, r.config.stepping, r.config.epsilon) for r in rows}) == 32
    lines = [json.loads(line) for line in parts.read_text().splitlines()]
    assert sorted(p["scene"] for p in lines) == sorted(scenes)  # each block written once, whole
    serial = sweep.sweep(["torus"], **GRID, reps=1, log=lambda _: None, renderer=renderer)
    assert _scores([r for r in rows if r.config.scene == "torus"]) == _scores(serial)


def test_references_on_workers_equal_a_serial_run_and_resume(tmp_path, monkeypatch):
    """`reference --all` on two workers writes the EXRs a serial run writes, to the bit (the renders are
    deterministic), and a run interrupted after one scene skips that scene when run again."""
    import numpy as np

    from sphere_tools import exr, references

    def run_in(folder, **kw):
        folder.mkdir()
        (folder / "manifest.json").write_text(references.MANIFEST.read_text())
        monkeypatch.setattr(references, "REFERENCES", folder)
        monkeypatch.setattr(references, "MANIFEST", folder / "manifest.json")
        lines = []
        references.regenerate(["sphere", "plane"], log=lines.append, **kw)
        return lines

    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    committed = references.MANIFEST
    run_in(serial)
    monkeypatch.setattr(references, "MANIFEST", committed)
    lines = run_in(parallel, workers=2)
    assert "cluster: 2 local worker processes" in lines
    for name in ("sphere", "plane"):
        a, b = exr.read(serial / f"{name}.exr"), exr.read(parallel / f"{name}.exr")
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a), name
    assert not (parallel / ".regenerate.json").exists()
    # The progress file of a run interrupted after sphere: a rerun makes plane only.
    manifest = json.loads((parallel / "manifest.json").read_text())
    inputs = references.inputs_hash(manifest, references.SIZE, references.SPP)
    (parallel / ".regenerate.json").write_text(json.dumps({"inputs": inputs, "done": ["sphere"]}))
    (parallel / "sphere.exr").unlink()
    (parallel / "plane.exr").unlink()
    lines = []
    references.regenerate(["sphere", "plane"], log=lines.append)
    assert any("resuming: 1 references" in line for line in lines), lines
    assert not (parallel / "sphere.exr").exists() and (parallel / "plane.exr").exists()


def test_a_worker_without_the_binary_is_shipped_it(sphere_bin, tmp_path, monkeypatch):
    """A worker lacking the binary (the file the run names is gone from the machine, as on another one) gets it
    with the tasks and renders the same rows; without shipping, the task fails with a message saying so."""
    import shutil

    from sphere_tools import cluster

    cache = tmp_path / "cache"
    monkeypatch.setenv("SPHERE_TOOLS_CACHE", str(cache))  # the worker processes inherit it
    mine = tmp_path / "build" / "sphere"
    mine.parent.mkdir()
    shutil.copy2(sphere_bin, mine)
    spec = ours.Binary(mine).spec()
    configs = [sweep.Config("sphere", "simd", "bounded", p, "floor", 1e-3, None, 1) for p in ("f32", "f64")]
    serial = sweep.run_block(spec, configs, 1, 1)
    shipment = ours.Shipment(mine)
    mine.unlink()
    with pytest.raises(RuntimeError, match="none shipped here"):
        dict(cluster.run([("lost", sweep.run_block, (spec, configs, 1, 1))], workers=1, retries=0))
    got = dict(cluster.run([("shipped", sweep.run_block, (spec, configs, 1, 1))], workers=2, ship=shipment))
    assert (cache / "bin" / spec[2] / "sphere").exists()
    keep = ("config", "flip", "psnr", "iou_min", "frac_gt1", "steps", "stalls")
    assert [{k: r[k] for k in keep} for r in got["shipped"]] == [{k: r[k] for k in keep} for r in serial]


def test_a_cluster_from_dask_jobqueue_runs_a_sweep(sphere_bin, tmp_path, monkeypatch):
    """The Slurm recipe of docs/cluster.md writes a job script that starts a worker of this checkout, and workers
    that dask-jobqueue starts itself (its LocalCluster: the same job machinery, the job run by bash here instead
    of sbatch) render a sweep given their scheduler's address, as the serial run does."""
    import sys

    import dask_jobqueue
    from dask_jobqueue.local import LocalCluster as JobQueueLocal
    from distributed import Client

    root = TOOLS.parent
    slurm = dask_jobqueue.SLURMCluster(
        cores=1,
        processes=1,
        memory="4GB",
        walltime="01:00:00",
        job_script_prologue=[f"cd {root}", "export PYTHONPATH=tools"],
        python="tools/.venv/bin/python",
        scheduler_options={"host": "127.0.0.1", "dashboard_address": None},
    )
    try:
        script = slurm.job_script()
    finally:
        slurm.close()
    assert "#SBATCH -t 01:00:00" in script and f"cd {root}\nexport PYTHONPATH=tools\n" in script
    assert "tools/.venv/bin/python -m distributed.cli.dask_worker tcp://127.0.0.1:" in script

    monkeypatch.setenv("PYTHONPATH", str(TOOLS))  # what the prologue exports, for the jobs started here
    jobs = JobQueueLocal(
        cores=1, processes=1, memory="2GB", python=sys.executable, scheduler_options={"host": "127.0.0.1"}
    )
    try:
        jobs.scale(jobs=2)
        with Client(jobs) as client:
            client.wait_for_workers(2, timeout=120)
            renderer = ours.Binary(sphere_bin)
            lines = []
            rows = sweep.sweep(
                ["sphere", "plane"],
                **GRID,
                reps=1,
                log=lines.append,
                renderer=renderer,
                scheduler=jobs.scheduler_address,
                parts=tmp_path / "j.parts.jsonl",
            )
            assert len(client.scheduler_info()["workers"]) == 2
    finally:
        jobs.close()
    serial = sweep.sweep(["sphere", "plane"], **GRID, reps=1, log=lambda _: None, renderer=renderer)
    assert _scores(rows) == _scores(serial) and len(rows) == 16
    assert any(jobs.scheduler_address in line for line in lines), lines
