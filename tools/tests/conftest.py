import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sphere_tools import metrics, ours, references


@pytest.fixture(scope="session")
def sphere_bin():
    """Our binary, built if needed (tools/test runs cargo test --release first, so usually a no-op)."""
    ours.build()
    assert ours.binary().exists(), ours.binary()
    return ours.binary()


@pytest.fixture(scope="session")
def manifest():
    return references.load_manifest()


@pytest.fixture(scope="session")
def render_vs_reference(sphere_bin, manifest, tmp_path_factory):
    """render_vs_reference(name, scene=None, extra=(), engine="baseline", precision="f64") -> metrics of our render
    of `scene` (default: scenes/NAME.json) with `extra` flags, at the settings of reference NAME, against
    reference/NAME.exr."""

    def run(name, scene=None, extra=(), engine="baseline", precision="f64"):
        entry = manifest["scenes"][name]
        out = tmp_path_factory.mktemp("ours") / f"{name}.exr"
        ours.render(
            scene or references.REPO / entry["scene"],
            out,
            size=(entry["width"], entry["height"]),
            spp=entry["spp"],
            shadows=None if "--shadows" in extra else entry["shadows"],
            engine=engine,
            precision=precision,
            extra=extra,
        )
        m, _ = metrics.compare_files(out, references.REFERENCES / f"{name}.exr")
        return m

    return run
