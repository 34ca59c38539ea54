rule viewer_scene:
    """One scene's viewer assets: every method's map and the truth at points A-D and the held-out points (LDR
    previews, error maps and RGBE for the exposure control), the render loop's frames, the ROI, probes,
    triangulation and metrics."""
    input:
        unpack(get_viewer_scene_inputs),
    output:
        directory("results/viewer/assets/{scene}"),
    params:
        scene=get_scene_config("points", "heldout"),
        methods=METHODS,
        code=code_of("viewer_scene.py"),
    log:
        "results/logs/viewer/{scene}.log",
    benchmark:
        "results/benchmarks/viewer/{scene}.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/viewer_scene.py"


rule viewer:
    """The interactive comparison viewer: open results/viewer/index.html in a browser (README, "The viewer")."""
    input:
        expand("results/viewer/assets/{scene}", scene=SCENES),
    output:
        html="results/viewer/index.html",
        assets=expand("results/viewer/assets/{name}", name=["viewer.js", "viewer.css", "manifest.js"]),
    params:
        code=code_of("viewer_page.py"),
    log:
        "results/logs/viewer/page.log",
    benchmark:
        "results/benchmarks/viewer/page.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/viewer_page.py"
