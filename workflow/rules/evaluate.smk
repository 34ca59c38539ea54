rule predict:
    """Every method's environment maps at points A-D of a scene (one job: the start-up is most of its time)."""
    input:
        unpack(get_all_method_inputs),
    output:
        expand("results/{{scene}}/predictions/{method}/{point}.exr", method=METHODS, point=POINTS),
    params:
        scene=get_scene_config("points"),
        methods=METHODS,
        device=config["training"]["device"],
        code=code_of("predict.py"),
    log:
        "results/logs/predict/{scene}.log",
    benchmark:
        "results/benchmarks/predict/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/predict.py"


rule evaluate_scene:
    """MSE, LPIPS, FLIP and sharpness of every method at a scene's points A-D (paper Tables 3-12), and the noise
    floor: the same metrics between the ground truth and an independent second render."""
    input:
        truth="results/{scene}/points",
        repeat="results/{scene}/points-repeat",
        triangulation="results/{scene}/triangulation.json",
        predictions=expand("results/{{scene}}/predictions/{method}/{point}.exr", method=METHODS, point=POINTS),
    output:
        **{metric: f"results/{{scene}}/tables/{metric}.csv" for metric in TABLE_METRICS},
    params:
        scene=get_scene_config("points"),
        methods=METHODS,
        noise_floor=NOISE_FLOOR,
        code=code_of("evaluate_scene.py"),
    log:
        "results/logs/evaluate/{scene}.log",
    benchmark:
        "results/benchmarks/evaluate/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_scene.py"


rule evaluate_heldout:
    """The same metrics over a scene's random held-out points: mean and 95 % bootstrap interval, paired
    differences with IDW, and the noise floor; every point's scores with its position, and the maps scored
    (results/{scene}/heldout_predictions/<method>/H###.exr, which the viewer shows)."""
    input:
        unpack(get_all_method_inputs),
        heldout="results/{scene}/heldout",
        repeat="results/{scene}/heldout-repeat",
    output:
        summary="results/{scene}/tables/heldout.csv",
        points="results/{scene}/tables/heldout_points.csv",
        predictions=directory("results/{scene}/heldout_predictions"),
    params:
        scene=get_scene_config("heldout"),
        methods=METHODS,
        bootstrap_samples=config["evaluation"]["bootstrap_samples"],
        device=config["training"]["device"],
        code=code_of("evaluate_heldout.py"),
    log:
        "results/logs/evaluate/{scene}_heldout.log",
    benchmark:
        "results/benchmarks/evaluate/{scene}_heldout.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_heldout.py"


rule combine_table:
    """All scenes' rows of one table, with the paper-layout markdown beside it."""
    input:
        get_table_inputs,
    output:
        report("results/tables/{table}.csv", caption="../report/accuracy.rst", category="Accuracy",
               labels={"table": "{table}"}),
    wildcard_constraints:
        table="mse|lpips|flip|sharpness|heldout|heldout_points|coverage|timing|fps|smoothness|compression|stack"
        "|probe_study",
    params:
        code=code_of("combine_table.py"),
    log:
        "results/logs/tables/{table}.log",
    benchmark:
        "results/benchmarks/tables/{table}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/combine_table.py"


rule figure_predictions:
    """Paper Fig 6: ground truth and predictions at one training and one held-out point per scene."""
    input:
        truth=expand("results/{scene}/points", scene=SCENES),
        predictions=expand("results/{scene}/predictions/{method}/{point}.exr", scene=SCENES,
                           method=FIGURE_METHODS, point=FIGURE_POINTS),
    output:
        predictions=report("results/figures/predictions.png", caption="../report/predictions.rst",
                           category="Accuracy"),
        errors=report("results/figures/error_maps.png", caption="../report/error_maps.rst", category="Accuracy"),
    params:
        scenes=list(SCENES),
        exposures=[scene.exposure for scene in SCENES.values()],
        methods=FIGURE_METHODS,
        points=FIGURE_POINTS,
        code=code_of("figure_predictions.py"),
    log:
        "results/logs/figures/predictions.log",
    benchmark:
        "results/benchmarks/figures/predictions.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_predictions.py"


rule paper_comparison:
    """Each CNN's MSE and LPIPS ratio to IDW at points A-D beside the paper's (Tables 3-12)."""
    input:
        mse="results/tables/mse.csv",
        lpips="results/tables/lpips.csv",
    output:
        report("results/tables/paper_comparison.csv", caption="../report/paper_comparison.rst", category="Accuracy"),
    params:
        code=code_of("paper_comparison.py"),
    log:
        "results/logs/tables/paper_comparison.log",
    benchmark:
        "results/benchmarks/tables/paper_comparison.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/paper_comparison.py"
