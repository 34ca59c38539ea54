"""The names of the models and methods that the tables show, importable without torch: the workflow reads
them every time it parses the Snakefile, and each job's script imports only what it uses."""

# the trained networks: methods.registry.MODEL_REGISTRY's keys (cnn2_residual: CNN2 correcting the IDW blend)
MODELS = ("cnn1", "cnn2", "cnn2_residual", "cnn3")
CNN_METHODS = MODELS
CNN1 = MODELS[0]  # the paper's fastest network, optimised: the other speed baseline (the depth-aware methods' goal)
REPROJECT = "reproject"  # the depth-aware warp of the simplex's probes (methods.reproject.Reprojection)
IDW = "idw"  # the paper's interpolated reflection probes: the baseline every method is compared with
PROBE_METHODS = (IDW, "barycentric", "nearest")  # blends of the captured probes (methods.probes.ProbeBlend)
METHODS = CNN_METHODS + (REPROJECT,) + PROBE_METHODS
STACKED_MODEL = "cnn1"  # what a volume scene's stack of planes is made of (methods.stack), and compared with
DEPTH_AWARE = (REPROJECT, "cnn3")  # the methods that warp probes with their depth
REALTIME_PROBE = "realtime_probe"  # the scene path traced at the query every frame (RealtimeProbe)
TIMING_ONLY = "timing only"  # marks a timing twin's `weights` label: random weights or maps, never scored
NOISE_FLOOR = "noise_floor"  # not a method: a second render of the truth, scored like one (RepeatRender)
FIGURE_METHODS = MODELS + (REPROJECT, IDW, "nearest")  # the predictions figure's columns
