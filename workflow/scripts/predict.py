from pathlib import Path

import torch

from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.evaluation.evaluate import predict_points
from probeinterp.methods.loader import load_methods
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    models_dir = Path(snakemake.input.models[0]).parent
    device = str(select_device(snakemake.params.device))  # the CNNs on CUDA where training was
    methods = load_methods(snakemake.params.methods, models_dir, snakemake.input.probes, triangulation, device=device)
    for name, method in methods.items():
        predict_points(method, scene, Path(snakemake.output[0]).parent.parent / name)
