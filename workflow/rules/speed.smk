rule speed_scene:
    """Prediction timing (paper section 4.2), render-loop FPS (Table 13) and smoothness for one scene, and
    every mirror-loop frame by method (the viewer's animation)."""
    input:
        unpack(get_all_method_inputs),
        scene=get_scene_file,
    output:
        timing="results/{scene}/tables/timing.csv",
        fps="results/{scene}/tables/fps.csv",
        smoothness="results/{scene}/tables/smoothness.csv",
        changes="results/{scene}/speed/frame_changes.npz",
        frames="results/{scene}/speed/loop_frames.npz",
        strip=report("results/figures/render_loop_{scene}.png", caption="../report/render_loop.rst",
                     category="Speed", labels={"scene": "{scene}"}),
    params:
        scene=get_scene_config("points"),
        methods=METHODS,
        device=config["training"]["device"],
        speed={key: value for key, value in config["speed"].items() if key != "variants"},
        render=config["render"],
        engine=config["engine"],
        code=code_of("speed_scene.py"),
    threads: WHOLE_MACHINE  # timings are taken with nothing else running
    log:
        "results/logs/speed/{scene}.log",
    benchmark:
        "results/benchmarks/speed/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/speed_scene.py"


rule tradeoff:
    """Time per prediction against held-out accuracy for every method, Pareto front marked."""
    input:
        timing="results/tables/timing.csv",
        heldout="results/tables/heldout.csv",
        variants=get_variant_tables(),
        compression=get_compression_table(),
        probe_study=get_probe_study_table(),
    output:
        table=report("results/tables/tradeoff.csv", caption="../report/tradeoff.rst", category="Speed"),
        figure=report("results/figures/tradeoff.png", caption="../report/tradeoff.rst", category="Speed"),
    params:
        code=code_of("tradeoff.py"),
    log:
        "results/logs/tables/tradeoff.log",
    benchmark:
        "results/benchmarks/tables/tradeoff.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/tradeoff.py"


rule figure_smoothness:
    """Frame-to-frame map change along the render-loop path: methods against ground truth."""
    input:
        expand("results/{scene}/speed/frame_changes.npz", scene=SCENES),
    output:
        report("results/figures/smoothness.png", caption="../report/smoothness.rst", category="Speed"),
    params:
        scenes=list(SCENES),
        code=code_of("figure_smoothness.py"),
    log:
        "results/logs/figures/smoothness.log",
    benchmark:
        "results/benchmarks/figures/smoothness.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_smoothness.py"


rule train_variant:
    """A CNN of another width or map size, for the speed-accuracy trade-off (same training otherwise)."""
    input:
        dataset="results/{scene}/dataset.npz",
    output:
        model="results/{scene}/models/variants/{model}_w{width}_h{height}.pt",
        history="results/{scene}/models/variants/{model}_w{width}_h{height}_loss.csv",
        summary="results/{scene}/models/variants/{model}_w{width}_h{height}_summary.json",
    params:
        settings=get_variant_settings,
        training=get_training_options,
        code=code_of("train.py"),
    threads: 1  # as rule train
    log:
        "results/logs/train/{scene}/variants/{model}_w{width}_h{height}.log",
    benchmark:
        "results/benchmarks/train/{scene}/variants/{model}_w{width}_h{height}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/train.py"


rule evaluate_variant:
    """A variant's held-out accuracy and time per prediction."""
    input:
        model="results/{scene}/models/variants/{model}_w{width}_h{height}.pt",
        heldout="results/{scene}/heldout",
        scene=get_scene_file,
    output:
        "results/{scene}/tables/variants/{model}_w{width}_h{height}.csv",
    params:
        scene=get_scene_config("points", "heldout"),
        device=config["training"]["device"],
        repeats=config["speed"]["repeats"],
        frames=config["speed"]["loop_frames"],
        code=code_of("evaluate_variant.py"),
    threads: WHOLE_MACHINE  # timed alone, as speed_scene
    log:
        "results/logs/evaluate/{scene}/variants/{model}_w{width}_h{height}.log",
    benchmark:
        "results/benchmarks/evaluate/{scene}/variants/{model}_w{width}_h{height}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_variant.py"
