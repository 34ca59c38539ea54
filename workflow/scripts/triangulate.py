import pandas as pd

from probeinterp.capture import scene_contacts
from probeinterp.config import load_scene
from probeinterp.logs import logged
from probeinterp.tables import write_table
from probeinterp.triangulation import Triangulation, coverage, log_coverage

with logged(snakemake.log[0]):
    scene = load_scene(snakemake.wildcards.scene, snakemake.config)
    triangulation = Triangulation.build(scene.probes)
    contacts = scene_contacts(scene, threads=snakemake.threads)  # raises for probes / points A-D in geometry
    rows = coverage(scene, triangulation, {name: len(found) for name, found in contacts.items()})
    log_coverage(rows, scene)
    write_table(pd.DataFrame(rows).astype({"inside_geometry": "Int64"}), snakemake.output.coverage)
    triangulation.to_json(snakemake.output.triangulation)
