# probe-interp: CNN reflection-probe interpolation (Gojkovic, Lesar, Marolt, WSCG 2024), end to end.
# Run: snakemake -c2 results/tables/mse.csv   (see README.md)

configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/capture.smk"
include: "workflow/rules/triangulate.smk"
include: "workflow/rules/dataset.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/speed.smk"
include: "workflow/rules/engine.smk"
include: "workflow/rules/stack.smk"
include: "workflow/rules/study.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/viewer.smk"


rule all:
    input:
        get_final_outputs(),
    default_target: True
