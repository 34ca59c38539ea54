use rule capture as capture_study with:
    output:
        directory("results/{scene}/study/captures/{study_capture}/{capture_set}"),
    params:
        capture=get_study_capture_params,
    log:
        "results/logs/study/{scene}/captures/{study_capture}/{capture_set}_capture.log",
    benchmark:
        "results/benchmarks/study/{scene}/captures/{study_capture}/{capture_set}_capture.tsv"


use rule pack_dataset as pack_study_dataset with:
    input:
        grid=get_study_grid_shards,
        probes="results/{scene}/study/captures/{study_capture}/probes",
        triangulation="results/{scene}/triangulation.json",
    output:
        "results/{scene}/study/captures/{study_capture}/dataset.npz",
    params:
        scene=get_study_scene_config,
        encoding=config["training"]["encoding"],
    log:
        "results/logs/study/{scene}/captures/{study_capture}/dataset.log",
    benchmark:
        "results/benchmarks/study/{scene}/captures/{study_capture}/dataset.tsv"


use rule pack_reprojected as pack_study_reprojected with:
    input:
        dataset="results/{scene}/study/captures/{study_capture}/dataset.npz",
        probes="results/{scene}/study/captures/{study_capture}/probes",
        triangulation="results/{scene}/triangulation.json",
    output:
        "results/{scene}/study/captures/{study_capture}/reprojected.npz",
    log:
        "results/logs/study/{scene}/captures/{study_capture}/reprojected.log",
    benchmark:
        "results/benchmarks/study/{scene}/captures/{study_capture}/reprojected.tsv"


rule train_study:
    """One model of the CNN study (config/study.yaml): its training settings as the study setting changes them,
    on the default run's capture or on the setting's own (a capture factor: map_height, grid_subsample)."""
    input:
        unpack(get_study_training_inputs),
    output:
        model="results/{scene}/study/{setting}/{model}.pt",
        history="results/{scene}/study/{setting}/{model}_loss.csv",
        summary="results/{scene}/study/{setting}/{model}_summary.json",
    params:
        settings=get_study_settings,
        training=get_training_options,
        code=code_of("train.py"),
    threads: 1  # as rule train
    resources:
        mem_mb=4000,
    log:
        "results/logs/study/{scene}/{setting}/{model}_train.log",
    benchmark:
        "results/benchmarks/study/{scene}/{setting}/{model}_train.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/train.py"


rule evaluate_study:
    """A study model's MSE, FLIP, LPIPS and sharpness at points A-D and at the held-out points."""
    input:
        model="results/{scene}/study/{setting}/{model}.pt",
        points="results/{scene}/points",
        heldout="results/{scene}/heldout",
    output:
        "results/{scene}/study/{setting}/{model}_scores.csv",
    params:
        scene=get_scene_config("points", "heldout"),
        device=config["training"]["device"],
        code=code_of("evaluate_study.py"),
    log:
        "results/logs/study/{scene}/{setting}/{model}_evaluate.log",
    benchmark:
        "results/benchmarks/study/{scene}/{setting}/{model}_evaluate.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_study.py"


rule table_study:
    """The CNN study's table and figure: every setting beside IDW and the noise floor at the same points."""
    input:
        get_study_inputs,
    output:
        table=report("results/tables/cnn_study.csv", caption="../report/cnn_study.rst", category="Training"),
        figure=report("results/figures/cnn_study.png", caption="../report/cnn_study.rst", category="Training"),
    params:
        runs=get_study_runs(),
        settings=config["study"]["settings"],
        code=code_of("table_study.py"),
    log:
        "results/logs/tables/cnn_study.log",
    benchmark:
        "results/benchmarks/tables/cnn_study.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/table_study.py"


rule evaluate_probe_study:
    """IDW and reproject on the default capture's probes and on finer ones (config/probe_study.yaml): scored at
    the held-out points beside the noise floor, and timed in turns with nothing else running, at the map's size
    and (timing twins over the scene's own depth) at speed.full_size_height."""
    input:
        probes=get_probe_study_probes,
        scene=get_scene_file,
        triangulation="results/{scene}/triangulation.json",
        heldout="results/{scene}/heldout",
        repeat="results/{scene}/heldout-repeat",
    output:
        "results/{scene}/tables/probe_study.csv",
    params:
        scene=get_scene_config("points", "heldout"),
        scales=PROBE_STUDY_SCALES,
        height=config["render"]["height"],
        speed={key: config["speed"].get(key) for key in ("repeats", "loop_frames", "max_timing_s", "full_size_height",
                                                          "full_size_repeats")},
        max_depth=config["render"]["max_depth"],
        code=code_of("evaluate_probe_study.py"),
    threads: WHOLE_MACHINE  # timings are taken with nothing else running
    log:
        "results/logs/study/{scene}/probe_study.log",
    benchmark:
        "results/benchmarks/study/{scene}/probe_study.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_probe_study.py"
