rule export_onnx:
    """A trained model as ONNX (opset 15, for Unity Sentis and ONNX Runtime) with its inputs, normalisation
    and map layout in the metadata; refused unless its maps match torch's."""
    input:
        "results/{scene}/models/{model}.pt",
    output:
        model="results/{scene}/models/{model}.onnx",
        check="results/{scene}/models/{model}_onnx.json",
    params:
        code=code_of("export_onnx.py"),
    threads: 1
    log:
        "results/logs/export/{scene}/{model}.log",
    benchmark:
        "results/benchmarks/export/{scene}/{model}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/export_onnx.py"


rule export_probe_meshes:
    """Every probe as a PLY mesh with its radiance as vertex colour and how `reproject` blends them, for an
    engine; refused unless Mitsuba's render of the meshes from a held-out point matches the warp."""
    input:
        probes="results/{scene}/probes",
        triangulation="results/{scene}/triangulation.json",
        heldout="results/{scene}/heldout",
    output:
        meshes=directory("results/{scene}/models/probe_meshes"),
        check="results/{scene}/models/probe_meshes.json",
    params:
        code=code_of("export_probe_meshes.py"),
    threads: 1
    log:
        "results/logs/export/{scene}/probe_meshes.log",
    benchmark:
        "results/benchmarks/export/{scene}/probe_meshes.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/export_probe_meshes.py"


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
        code=code_of("prefilter_points.py"),
    log:
        "results/logs/prefilter/{scene}.log",
    benchmark:
        "results/benchmarks/prefilter/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/prefilter_points.py"


rule quantize_int8:
    """int8 post-training quantisation of an exported CNN1 or CNN2, calibrated on the training positions."""
    input:
        model="results/{scene}/models/{model}.pt",
        onnx="results/{scene}/models/{model}.onnx",
        dataset="results/{scene}/dataset.npz",
    output:
        model="results/{scene}/models/{model}_int8.onnx",
        check="results/{scene}/models/{model}_int8.json",
    wildcard_constraints:
        model="|".join(COMPRESSED_MODELS),
    params:
        code=code_of("quantize_int8.py"),
    threads: 1
    log:
        "results/logs/compress/{scene}/{model}_int8.log",
    benchmark:
        "results/benchmarks/compress/{scene}/{model}_int8.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/quantize_int8.py"


rule prune:
    """CNN1 or CNN2 with a share of every hidden convolution's channels removed, cut from the model's snapshot
    and trained the epochs that remain at its new width."""
    input:
        snapshot="results/{scene}/models/{model}_snapshot.pt",
        dataset="results/{scene}/dataset.npz",
    output:
        model="results/{scene}/models/compressed/{model}_pruned.pt",
        history="results/{scene}/models/compressed/{model}_pruned_loss.csv",
        summary="results/{scene}/models/compressed/{model}_pruned_summary.json",
    wildcard_constraints:
        model="|".join(COMPRESSED_MODELS),
    params:
        settings=get_model_settings,
        training=get_training_options,
        pruning=config["compression"]["pruning"],
        code=code_of("prune.py"),
    threads: 1  # as rule train
    log:
        "results/logs/compress/{scene}/{model}_pruned.log",
    benchmark:
        "results/benchmarks/compress/{scene}/{model}_pruned.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/prune.py"


rule evaluate_compression:
    """Held-out accuracy and time per prediction (trained size and full size, against IDW timed in the same
    job) of every compressed variant of a scene's CNN1 and CNN2."""
    input:
        unpack(get_compression_inputs),
        heldout="results/{scene}/heldout",
        probes="results/{scene}/probes",
        triangulation="results/{scene}/triangulation.json",
        dataset="results/{scene}/dataset.npz",
    output:
        "results/{scene}/tables/compression.csv",
    params:
        scene=get_scene_config("points", "heldout"),
        models=COMPRESSED_MODELS,
        speed={key: value for key, value in config["speed"].items() if key != "variants"},
        code=code_of("evaluate_compression.py"),
    threads: WHOLE_MACHINE  # timed alone, as speed_scene
    log:
        "results/logs/evaluate/{scene}/compression.log",
    benchmark:
        "results/benchmarks/evaluate/{scene}/compression.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_compression.py"
