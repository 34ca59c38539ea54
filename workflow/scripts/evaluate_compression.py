import pandas as pd
import torch

from probeinterp.core.logs import logged
from probeinterp.core.names import IDW
from probeinterp.evaluation.compression import compression_variants, evaluate_compression
from probeinterp.evaluation.render_loop import loop_path
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.learning.dataset import training_positions
from probeinterp.methods.probes import ProbeBlend
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    torch.set_num_threads(snakemake.threads)
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    speed, files = snakemake.params.speed, snakemake.input
    path = loop_path(scene.positions("points"), speed["loop_frames"])
    idw = ProbeBlend.from_files(IDW, files.probes, Triangulation.from_json(files.triangulation))
    calibration = training_positions(files.dataset)
    rows = []
    for model in snakemake.params.models:
        variants = compression_variants(files[f"{model}_model"], files[f"{model}_onnx"], files.get(f"{model}_int8"),
                                        files.get(f"{model}_pruned"), calibration)
        rows += evaluate_compression(scene, variants, idw, files.heldout, path, speed["repeats"],
                                     speed["full_size_height"], speed["full_size_repeats"], speed.get("max_timing_s"))
    write_layout_table(pd.DataFrame(rows), "compression", snakemake.output[0], per_scene=True)
