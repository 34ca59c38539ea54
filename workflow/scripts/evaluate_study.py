from probeinterp.core.atomic import atomic_path
from probeinterp.core.device import select_device
from probeinterp.core.logs import logged
from probeinterp.evaluation.study import score_study_model
from probeinterp.methods.cnn import CNNMethod
from probeinterp.scene.config import load_scene

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    method = CNNMethod.load(snakemake.input.model, device=str(select_device(snakemake.params.device)))
    scores = score_study_model(scene, method, snakemake.input.points, snakemake.input.heldout)
    with atomic_path(snakemake.output[0]) as tmp:
        scores.to_csv(tmp, index=False)
