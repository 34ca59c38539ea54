rule train:
    """Train CNN1, CNN2 (paper section 3.4) or CNN3 on one scene; resumable from its checkpoint."""
    input:
        unpack(get_training_inputs),
    output:
        model="results/{scene}/models/{model}.pt",
        history="results/{scene}/models/{model}_loss.csv",
        summary="results/{scene}/models/{model}_summary.json",
        # the model compression.pruning.epochs before the end: where its pruned variant continues from
        snapshot="results/{scene}/models/{model}_snapshot.pt",
    params:
        settings=get_model_settings,
        training=get_training_options,
        snapshot_epoch=get_snapshot_epoch,
        code=code_of("train.py"),
    threads: 1  # two 1-thread trainings at once outrun one 2-thread training on 2 cores (python -m probeinterp.evaluation.bench --threads 1 2)
    resources:
        mem_mb=4000,
    priority: training_priority
    log:
        "results/logs/train/{scene}/{model}.log",
    benchmark:
        "results/benchmarks/train/{scene}/{model}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/train.py"


rule table_training:
    """Paper Tables 1 and 2: last loss and training time per scene and model."""
    input:
        summaries=expand("results/{scene}/models/{model}_summary.json", scene=SCENES, model=MODELS),
    output:
        loss=report("results/tables/loss.csv", caption="../report/loss.rst", category="Training"),
        time=report("results/tables/training_time.csv", caption="../report/training_time.rst", category="Training"),
    params:
        code=code_of("table_training.py"),
    log:
        "results/logs/tables/training.log",
    benchmark:
        "results/benchmarks/tables/training.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/table_training.py"


rule figure_loss_curves:
    """Paper Fig 4: loss curves of both CNNs for each scene."""
    input:
        histories=expand("results/{scene}/models/{model}_loss.csv", scene=SCENES, model=MODELS),
    output:
        report("results/figures/loss_curves.png", caption="../report/loss_curves.rst", category="Training"),
    params:
        runs=[(scene, model) for scene in SCENES for model in MODELS],
        code=code_of("figure_loss_curves.py"),
    log:
        "results/logs/figures/loss_curves.log",
    benchmark:
        "results/benchmarks/figures/loss_curves.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/figure_loss_curves.py"
