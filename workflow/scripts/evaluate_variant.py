import pandas as pd
import torch

from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.evaluation.evaluate import evaluate_variant
from probeinterp.evaluation.render_loop import loop_path
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.methods.cnn import CNNMethod
from probeinterp.scene.config import load_scene

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    points = scene.positions("points")
    path = loop_path(points, snakemake.params.frames)
    device = str(select_device(snakemake.params.device))  # as speed_scene
    row = evaluate_variant(scene, CNNMethod.load(snakemake.input.model, device), snakemake.input.heldout, path,
                           snakemake.params.repeats)
    write_layout_table(pd.DataFrame([row]), "variant", snakemake.output[0], per_scene=True)
