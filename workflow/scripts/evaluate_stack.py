from probeinterp.config import load_scene
from probeinterp.evaluate import evaluate_heldout
from probeinterp.logs import logged
from probeinterp.methods import CNNMethod, ProbeBlend
from probeinterp.stack import BLENDS, PlaneStack, stack_table
from probeinterp.tables import write_table
from probeinterp.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    planes = [CNNMethod.load(path) for path in snakemake.input.planes]
    stacks = [PlaneStack(planes, snakemake.params.heights, blend) for blend in BLENDS]
    methods = {"cnn1": CNNMethod.load(snakemake.input.model), **{stack.name: stack for stack in stacks},
               "idw": ProbeBlend.from_files("idw", snakemake.input.probes, triangulation)}
    samples = snakemake.params.bootstrap_samples
    summary, points = evaluate_heldout(scene, methods, snakemake.input.heldout, samples, triangulation)
    write_table(stack_table(summary, points, samples), snakemake.output[0], index=["metric", "method"], columns="scene",
                values="mean")
