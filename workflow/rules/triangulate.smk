rule triangulate:
    """Delaunay triangulation of a scene's probes in x-z, and how much of what is evaluated it covers:
    ROI area, training grid, held-out points and points A-D outside the probes' convex hull, and the
    positions inside geometry (tested on the loaded Mitsuba scene; capture drops the same ones)."""
    input:
        scene=get_scene_file,
    output:
        triangulation="results/{scene}/triangulation.json",
        coverage="results/{scene}/tables/coverage.csv",
    params:
        scene=get_scene_config(*pi_config.CAPTURE_SETS),
        code=code_of("triangulate.py"),
    priority: training_priority
    log:
        "results/logs/triangulate/{scene}.log",
    benchmark:
        "results/benchmarks/triangulate/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/triangulate.py"
