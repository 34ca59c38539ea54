import pandas as pd

from probeinterp.core.logs import logged
from probeinterp.evaluation.tables import write_table

with logged(snakemake.log[0]):
    frame = pd.concat([pd.read_csv(path) for path in snakemake.input], ignore_index=True)
    metric = snakemake.wildcards.table
    if metric in ("heldout", "stack"):
        write_table(frame, snakemake.output[0], index=["metric", "method"], columns="scene", values="mean")
    elif metric == "heldout_points":
        write_table(frame, snakemake.output[0], index=["scene", "point", "y"], columns="method", values="mse")
    elif metric == "timing":
        write_table(frame, snakemake.output[0], index=["method", "variant", "map_size"], columns="scene",
                    values="total_ms")
    elif metric == "coverage":
        write_table(frame, snakemake.output[0], index="scene", columns="set", values="share_outside")
    elif metric == "compression":
        write_table(frame, snakemake.output[0], index=["model", "variant"], columns="scene", values="full_total_vs_idw")
    elif metric == "fps":
        write_table(frame, snakemake.output[0], index=["material", "method"], columns="scene", values="fps")
    elif metric == "smoothness":
        write_table(frame, snakemake.output[0], index="method", columns="scene", values="max_excess")
    else:
        write_table(frame, snakemake.output[0], index=["scene", "point"], columns="method", values=metric)
