"""The viewer's page: index.html and its script and style (package data, static/), and the manifest of every
scene's assets, which the page reads as a script so that it also works opened from file://."""
from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

from ..core.atomic import write_text
from .assets import MANIFEST, ViewerError

ASSETS = "assets"  # beside index.html, which loads assets/viewer.js, assets/viewer.css and assets/manifest.js
STATIC = ("viewer.js", "viewer.css")


def build_page(scene_dirs: list[str | Path], html_path: str | Path) -> dict:
    """Write index.html to `html_path`, and the page's script, style and manifest.js to the assets folder
    beside it, for the scenes whose assets (build_scene_assets) are in `scene_dirs`, in that order."""
    html_path = Path(html_path)
    assets_dir = html_path.parent / ASSETS
    scenes = []
    for folder in map(Path, scene_dirs):
        manifest = folder / MANIFEST
        if not manifest.is_file():
            raise ViewerError(f"{manifest}: missing; build the scene's assets first (rule viewer_scene)")
        scene = json.loads(manifest.read_text())
        scene["base"] = Path(os.path.relpath(folder, html_path.parent)).as_posix()  # what the page loads from
        scenes.append(scene)
    static = resources.files(__package__) / "static"
    for name in STATIC:
        write_text(assets_dir / name, (static / name).read_text())
    write_text(assets_dir / "manifest.js", f"window.PROBE_VIEWER = {json.dumps({'scenes': scenes})};\n")
    write_text(html_path, (static / "index.html").read_text())
    return {"scenes": [scene["name"] for scene in scenes], "html": str(html_path)}
