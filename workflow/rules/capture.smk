rule capture:
    """Render one capture set of a scene: probes, points A-D, held-out points (each of these two also
    repeated with an independent seed, for the noise floor), or one training-grid shard."""
    input:
        scene=get_scene_file,
    output:
        directory("results/{scene}/{capture_set}"),
    params:
        capture=get_capture_params,
        code=code_of("capture.py"),
    threads: 1
    resources:
        mem_mb=2000,
    priority: capture_priority
    log:
        "results/logs/capture/{scene}/{capture_set}.log",
    benchmark:
        "results/benchmarks/capture/{scene}/{capture_set}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/capture.py"
