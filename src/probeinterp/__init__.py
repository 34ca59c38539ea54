"""probe-interp: reflection-probe interpolation (Gojkovic, Lesar, Marolt, WSCG 2024) as a reproducible pipeline.

Layers, each a subpackage that imports only from the ones before it (checked by tests/test_architecture.py):

- core: files, panoramas, encodings, names and devices, shared by every layer;
- scene: configs and scene files, probe triangulations, the Mitsuba scene;
- capture: HDR panoramas rendered at a scene's capture positions;
- methods: every way of getting an environment map at a point, behind one protocol;
- learning: datasets, training and pruning of the CNNs;
- engine: what an engine loads (ONNX, int8, GGX-prefiltered maps);
- evaluation: metrics, timing, render loops, tables and figures.

The command line (`probeinterp`, cli.py) sits on top. Each layer's __init__ names its public API and loads it
lazily, so that importing one name does not import the layer's heavy dependencies (torch, Mitsuba).
"""
