rule figure_triangulation:
    """Paper Fig 3: every scene's ROI, training grid, probe triangulation and points A-D."""
    input:
        triangulations=expand("results/{scene}/triangulation.json", scene=SCENES),
        scenes=[str(scene.path) for scene in SCENES.values()],
    output:
        report("results/figures/triangulation.png", caption="../report/triangulation.rst", category="Scenes"),
    params:
        scenes=list(SCENES),
        scene=get_scene_config("points", "grid"),
        code=code_of("figure_triangulation.py"),
    log:
        "results/logs/figures/triangulation.log",
    benchmark:
        "results/benchmarks/figures/triangulation.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_triangulation.py"


rule figure_error_by_height:
    """Volume scenes: held-out error of every method against the point's height."""
    input:
        points=expand("results/{scene}/tables/heldout_points.csv", scene=VOLUME_SCENES),
    output:
        report("results/figures/error_by_height.png", caption="../report/error_by_height.rst", category="Accuracy"),
    params:
        scenes=VOLUME_SCENES,
        methods=FIGURE_METHODS,
        code=code_of("figure_error_by_height.py"),
    log:
        "results/logs/figures/error_by_height.log",
    benchmark:
        "results/benchmarks/figures/error_by_height.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_error_by_height.py"


rule figure_scenes:
    """Paper Fig 5: one ground-truth panorama (point A) per scene."""
    input:
        points=expand("results/{scene}/points", scene=SCENES),
    output:
        report("results/figures/scenes.png", caption="../report/scenes.rst", category="Scenes"),
    params:
        scenes=list(SCENES),
        exposures=[scene.exposure for scene in SCENES.values()],
        code=code_of("figure_scenes.py"),
    log:
        "results/logs/figures/scenes.log",
    benchmark:
        "results/benchmarks/figures/scenes.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_scenes.py"
