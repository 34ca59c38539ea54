rule pack_dataset:
    """Pack a scene's training grid, probe maps, coordinates and IDW weights into one .npz (the grid less
    the positions capture dropped as inside geometry, listed in each shard's dropped.json)."""
    input:
        grid=get_grid_shards,
        probes="results/{scene}/probes",
        triangulation="results/{scene}/triangulation.json",
    output:
        "results/{scene}/dataset.npz",  # kept: small, and the variants of the trade-off train from it too
    params:
        scene=get_scene_config("grid"),
        encoding=config["training"]["encoding"],
        code=code_of("pack_dataset.py"),
    priority: training_priority
    log:
        "results/logs/dataset/{scene}.log",
    benchmark:
        "results/benchmarks/dataset/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/pack_dataset.py"


rule pack_reprojected:
    """CNN3's inputs: every training sample's simplex of probes warped to its position (depth-aware
    reprojection), with the probes' geometry the model keeps."""
    input:
        dataset="results/{scene}/dataset.npz",
        probes="results/{scene}/probes",
        triangulation="results/{scene}/triangulation.json",
    output:
        "results/{scene}/reprojected.npz",
    params:
        code=code_of("pack_reprojected.py"),
    threads: 1
    priority: training_priority
    log:
        "results/logs/dataset/{scene}_reprojected.log",
    benchmark:
        "results/benchmarks/dataset/{scene}_reprojected.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/pack_reprojected.py"
