rule plane_dataset:
    """One level of a volume scene's training grid as a planar training set (the stack of planes)."""
    input:
        dataset="results/{scene}/dataset.npz",
    output:
        "results/{scene}/planes/{plane}/dataset.npz",
    params:
        height=lambda wildcards: get_planes(wildcards)[wildcards.plane],
        code=code_of("plane_dataset.py"),
    log:
        "results/logs/planes/{scene}/{plane}_dataset.log",
    benchmark:
        "results/benchmarks/planes/{scene}/{plane}_dataset.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/plane_dataset.py"


rule train_plane:
    """CNN1 of one plane of the stack, with the volume model's settings (so each sample is seen as often)."""
    input:
        dataset="results/{scene}/planes/{plane}/dataset.npz",
    output:
        model="results/{scene}/planes/{plane}/{model}.pt",
        history="results/{scene}/planes/{plane}/{model}_loss.csv",
        summary="results/{scene}/planes/{plane}/{model}_summary.json",
    wildcard_constraints:
        model=STACKED_MODEL,
    params:
        settings=get_model_settings,
        training=get_training_options,
        code=code_of("train.py"),
    threads: 1  # as rule train
    resources:
        mem_mb=4000,
    log:
        "results/logs/planes/{scene}/{plane}_{model}.log",
    benchmark:
        "results/benchmarks/planes/{scene}/{plane}_{model}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/train.py"


rule evaluate_stack:
    """Held-out accuracy of the stack of planes (linear and nearest in height) against the volume's CNN1 and
    IDW over its tetrahedra, on the same points."""
    input:
        planes=get_plane_models,
        model=f"results/{{scene}}/models/{STACKED_MODEL}.pt",
        probes="results/{scene}/probes",
        triangulation="results/{scene}/triangulation.json",
        heldout="results/{scene}/heldout",
    output:
        "results/{scene}/tables/stack.csv",
    params:
        scene=get_scene_config("heldout"),
        heights=lambda wildcards: list(get_planes(wildcards).values()),
        bootstrap_samples=config["evaluation"]["bootstrap_samples"],
        code=code_of("evaluate_stack.py"),
    log:
        "results/logs/evaluate/{scene}_stack.log",
    benchmark:
        "results/benchmarks/evaluate/{scene}_stack.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/evaluate_stack.py"
