import pandas as pd
import torch

from probeinterp.config import load_scene
from probeinterp.evaluate import evaluate_variant
from probeinterp.logs import logged
from probeinterp.methods import CNNMethod
from probeinterp.render_loop import loop_path
from probeinterp.tables import write_table
from probeinterp.train import select_device

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    points = scene.positions("points")
    path = loop_path(points, snakemake.params.frames)
    device = str(select_device(snakemake.config["training"]["device"]))  # as speed_scene
    row = evaluate_variant(scene, CNNMethod.load(snakemake.input.model, device), snakemake.input.heldout, path,
                           snakemake.params.repeats)
    write_table(pd.DataFrame([row]), snakemake.output[0])
