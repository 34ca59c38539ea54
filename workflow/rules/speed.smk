rule speed_scene:
    """Prediction timing (paper section 4.2), render-loop FPS (Table 13) and smoothness for one scene."""
    input:
        unpack(get_all_method_inputs),
        scene=get_scene_file,
    output:
        timing="results/{scene}/tables/timing.csv",
        fps="results/{scene}/tables/fps.csv",
        smoothness="results/{scene}/tables/smoothness.csv",
        changes="results/{scene}/speed/frame_changes.npz",
        strip=report("results/figures/render_loop_{scene}.png", caption="../report/render_loop.rst",
                     category="Speed", labels={"scene": "{scene}"}),
    params:
        methods=METHODS,
        speed=config["speed"],
        render=config["render"],
    threads: 2  # the whole machine: timings are taken with nothing else running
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
    output:
        table=report("results/tables/tradeoff.csv", caption="../report/tradeoff.rst", category="Speed"),
        figure=report("results/figures/tradeoff.png", caption="../report/tradeoff.rst", category="Speed"),
    log:
        "results/logs/tables/tradeoff.log",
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
    log:
        "results/logs/figures/smoothness.log",
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_smoothness.py"
