rule export_onnx:
    """A trained model as ONNX (opset 15, for Unity Sentis and ONNX Runtime) with its inputs, normalisation
    and map layout in the metadata; refused unless its maps match torch's."""
    input:
        "results/{scene}/models/{model}.pt",
    output:
        model="results/{scene}/models/{model}.onnx",
        check="results/{scene}/models/{model}_onnx.json",
    threads: 1
    log:
        "results/logs/export/{scene}/{model}.log",
    conda:
        CONDA_ENV
    script:
        "../scripts/export_onnx.py"


rule prefilter_points:
    """What an engine loads at points A-D: each method's map as a GGX-prefiltered mip chain (latlong parts)
    and as cube faces (OpenGL / Unity order)."""
    input:
        expand("results/{{scene}}/predictions/{method}/{point}.exr", method=PREFILTER_METHODS, point=POINTS),
    output:
        chains=expand("results/{{scene}}/prefiltered/{method}/{point}.ggx.exr", method=PREFILTER_METHODS, point=POINTS),
        cubes=expand("results/{{scene}}/prefiltered/{method}/{point}.cube.exr", method=PREFILTER_METHODS, point=POINTS),
    params:
        engine=config["engine"],
    log:
        "results/logs/prefilter/{scene}.log",
    benchmark:
        "results/benchmarks/prefilter/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/prefilter_points.py"
