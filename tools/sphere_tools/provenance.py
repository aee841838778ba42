"""How an image was made, as its EXR header says (`sphere:KEY` text attributes, src/provenance.rs), and which of
those settings differ between two images: what `compare` says before any figure, so that a soft-shadow render
compared with a hard-shadow reference, or spp 1 with spp 3, is named as such instead of merely failing."""

import json

PREFIX = "sphere:"
# Keys that say who or where, not how: they may differ between images of the same render.
IDENTITY = ("renderer", "revision", "scene")
# The settings of the reference renderer (tools/sphere_tools/reference.py reads these and no others).
REFERENCE_SETTINGS = ("falloff", "ambient", "specular", "background", "epsilon", "max_distance")


def read(path) -> dict:
    """The `sphere:` attributes of the EXR at `path`, without the prefix ({} for an EXR without them)."""
    import OpenEXR

    # Inside the `with`: closing the file empties the header dict OpenEXR handed out.
    with OpenEXR.File(str(path)) as f:
        return {k[len(PREFIX) :]: v for k, v in f.header().items() if isinstance(k, str) and k.startswith(PREFIX)}


def attributes(made: dict) -> dict:
    """`made` as EXR header attributes: prefixed names, text values (numbers and lists as JSON)."""
    return {PREFIX + k: v if isinstance(v, str) else json.dumps(v) for k, v in made.items()}


def of_reference(entry: dict, scene_settings: dict) -> dict:
    """What a reference records: its manifest entry's settings and the scene's settings the reference uses."""
    made = {"renderer": "sphere-reference", "scene": entry["scene"], "scene_sha256": entry["scene_sha256"]}
    for key in ("width", "height", "spp", "shadows", "max_depth", "rotation_convention", "segments"):
        made[key] = entry[key]
    for key in REFERENCE_SETTINGS:
        made[key] = scene_settings[key]
    return made


def _value(text):
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        return text


def differences(ours: dict, ref: dict) -> list[str]:
    """The settings recorded in both that differ, as `KEY: A here, B in the reference`, in `ours`'s order."""
    out = []
    for key, mine in ours.items():
        if key in IDENTITY or key not in ref:
            continue
        a, b = _value(mine), _value(ref[key])
        if a != b:
            out.append(f"{key}: {mine} here, {ref[key]} in the reference")
    return out
