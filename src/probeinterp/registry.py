"""The names of the models and methods that the tables show, importable without torch: the workflow reads
them every time it parses the Snakefile, and each job's script imports only what it uses."""

MODELS = ("cnn1", "cnn2", "cnn3")  # the trained networks (models.build_model)
CNN_METHODS = MODELS
REPROJECT = "reproject"  # the depth-aware warp of the simplex's probes (reproject.Reprojection)
PROBE_METHODS = ("idw", "barycentric", "nearest")
METHODS = CNN_METHODS + (REPROJECT,) + PROBE_METHODS
DEPTH_AWARE = (REPROJECT, "cnn3")  # the methods that warp probes with their depth
NOISE_FLOOR = "noise_floor"  # not a method: a second render of the truth, scored like one (RepeatRender)
