rule triangulate:
    """Delaunay triangulation of a scene's probes in x-z."""
    input:
        scene=get_scene_file,
    output:
        "results/{scene}/triangulation.json",
    log:
        "results/logs/triangulate/{scene}.log",
    benchmark:
        "results/benchmarks/triangulate/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/triangulate.py"
