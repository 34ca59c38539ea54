rule export_onnx:
    """A trained model as ONNX (opset 15, for Unity Sentis and ONNX Runtime) with its inputs, normalisation
    and map layout in the metadata; refused unless its maps match torch's."""
    input:
        "results/{scene}/models/{model}.pt",
    output:
        model="results/{scene}/models/{model}.onnx",
        check="results/{scene}/models/{model}_onnx.json",
    threads: 1
    log:
        "results/logs/export/{scene}/{model}.log",
    conda:
        CONDA_ENV
    script:
        "../scripts/export_onnx.py"
