import numpy as np
import pandas as pd
import torch
from PIL import Image

from probeinterp.capture.render import PanoramaRenderer, scene_geometry
from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.core.names import CNN_METHODS, DEPTH_AWARE
from probeinterp.evaluation.render_loop import loop_path, measure
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.evaluation.timing import timing_rows
from probeinterp.methods.loader import load_methods
from probeinterp.methods.realtime import RealtimeProbe
from probeinterp.scene.config import load_scene
from probeinterp.scene.placement import free_space
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    speed, render = snakemake.params.speed, snakemake.params.render
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    models_dir = snakemake.input.models[0].rsplit("/", 1)[0]
    device = str(select_device(snakemake.params.device))  # the CNNs timed where they trained
    plain = load_methods(snakemake.params.methods, models_dir, snakemake.input.probes, triangulation, device=device)
    fast = load_methods(CNN_METHODS, models_dir, snakemake.input.probes, triangulation, fast=True, device=device)
    points = scene.positions("points")
    path = loop_path(points, speed["loop_frames"])

    full_size_skip = () if speed["full_size_depth_methods"] else DEPTH_AWARE
    timing = timing_rows(scene.name, [*plain.values(), *fast.values()], path, scene.exposure, speed["repeats"],
                         speed["full_size_height"], speed["full_size_repeats"], full_size_skip, speed.get("max_timing_s"),
                         scene_geometry(scene, render["max_depth"], snakemake.threads))
    write_layout_table(pd.DataFrame(timing), "timing", snakemake.output.timing, per_scene=True)

    renderer = PanoramaRenderer(scene, render["height"], render["spp"], render["max_depth"], snakemake.threads)
    loop_methods = {**fast, **{k: v for k, v in plain.items() if k not in fast}}
    engine = snakemake.params.engine
    rough = dict(speed["rough_sphere"], chain_roughness=engine["roughness"], samples=engine["samples"])
    fps, smoothness, changes, strip, loop_frames = measure(scene.name, loop_methods, RealtimeProbe(renderer), path,
                                                           scene.exposure, speed["frame_size"], rough,
                                                           free=free_space(scene.objects, path))
    write_layout_table(pd.DataFrame(fps), "fps", snakemake.output.fps, per_scene=True)
    write_layout_table(pd.DataFrame(smoothness), "smoothness", snakemake.output.smoothness, per_scene=True)
    np.savez(snakemake.output.changes, **changes)
    np.savez_compressed(snakemake.output.frames, **loop_frames)
    Image.fromarray(strip).save(snakemake.output.strip)
