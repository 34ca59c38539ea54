import pandas as pd

from probeinterp.capture.render import scene_contacts
from probeinterp.core.logs import logged
from probeinterp.evaluation.tables import write_layout_table
from probeinterp.scene.config import load_scene
from probeinterp.scene.triangulation import Triangulation, coverage, log_coverage

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.params.scene)
    triangulation = Triangulation.build(scene.probes)
    contacts = scene_contacts(scene, threads=snakemake.threads)  # raises for probes / points A-D in geometry
    rows = coverage(scene, triangulation, {name: len(found) for name, found in contacts.items()})
    log_coverage(rows, scene)
    write_layout_table(pd.DataFrame(rows).astype({"inside_geometry": "Int64"}), "coverage", snakemake.output.coverage,
                       per_scene=True)
    triangulation.to_json(snakemake.output.triangulation)
