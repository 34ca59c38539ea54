from probeinterp.core.logs import logged
from probeinterp.core.names import IDW, STACKED_MODEL
from probeinterp.evaluation.evaluate import evaluate_heldout
from probeinterp.evaluation.tables import stack_table, write_layout_table
from probeinterp.methods.cnn import CNNMethod
from probeinterp.methods.probes import ProbeBlend
from probeinterp.methods.stack import BLENDS, PlaneStack
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    triangulation = Triangulation.from_json(snakemake.input.triangulation)
    planes = [CNNMethod.load(path) for path in snakemake.input.planes]
    stacks = [PlaneStack(planes, snakemake.params.heights, blend) for blend in BLENDS]
    methods = {STACKED_MODEL: CNNMethod.load(snakemake.input.model), **{stack.name: stack for stack in stacks},
               IDW: ProbeBlend.from_files(IDW, snakemake.input.probes, triangulation)}
    samples = snakemake.params.bootstrap_samples
    summary, points = evaluate_heldout(scene, methods, snakemake.input.heldout, samples, triangulation)
    write_layout_table(stack_table(summary, points, samples), "stack", snakemake.output[0], per_scene=True)
