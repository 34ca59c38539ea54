from pathlib import Path

from snakemake.utils import min_version

import probeinterp.scene.config as pi_config
from probeinterp.capture.settings import capture_params
from probeinterp.core.provenance import code_digest
from probeinterp.core.names import CNN_METHODS, DEPTH_AWARE, FIGURE_METHODS, METHODS, NOISE_FLOOR, STACKED_MODEL
from probeinterp.evaluation.metrics import TABLE_METRICS
from probeinterp.learning.planes import plane_heights

min_version("9.0")

# Validate the config and every scene file before any job is scheduled: a bad key fails here, by name.
config.update(pi_config.validate_config(config, "config"))
SCENES = {name: pi_config.load_scene(name, config) for name in config["scenes"]}
VOLUME_SCENES = [name for name, scene in SCENES.items() if scene.dimension == 3]
STACK_SCENES = config["stack_of_planes"]["scenes"]
PROBE_STUDY_SCENES = config["probe_study"]["scenes"]
PROBE_STUDY_SCALES = [1, *config["probe_study"]["scales"]]  # 1: the default capture's probes
for _name in STACK_SCENES:
    if _name not in VOLUME_SCENES:
        raise ValueError(f"config: stack_of_planes.scenes: '{_name}' is not a volume scene of this config "
                         f"(volume scenes: {', '.join(VOLUME_SCENES) or 'none'})")
GRID_SHARDS = [f"grid-{i:02d}" for i in range(config["capture"]["grid_shards"])]
STUDY_CAPTURES = pi_config.study_captures(config)  # the study's captures at another map size or grid density
MODELS = list(CNN_METHODS)
POINTS = list(pi_config.POINT_NAMES)
PREFILTER_METHODS = config["engine"]["prefilter_methods"]
COMPRESSED_MODELS = config["compression"]["models"]
COMPRESSION_VARIANTS = config["compression"]["variants"]  # none: no compression table (the default's budget)
FIGURE_POINTS = ["A", "C"]  # one point in the training set, one outside (paper Fig 6)
CONDA_ENV = "../../environment.yml"
# Snakemake lowers a rule's threads to --cores: a timing job asking for more than any machine has gets
# every core, so nothing is scheduled beside it (workflow.cores cannot be read where no --cores is given).
WHOLE_MACHINE = 4096


wildcard_constraints:
    scene="[A-Za-z0-9_]+",
    capture_set="probes|points|heldout|points-repeat|heldout-repeat|grid-[0-9]+",
    model="|".join(MODELS),
    method="|".join(METHODS),
    width="[0-9]+",
    plane="level[0-9]+",
    setting="[A-Za-z0-9_]+",
    height="[0-9]+",
    study_capture="|".join(STUDY_CAPTURES) or "(?!)",  # (?!): none, where no study setting needs its own


def code_of(script):
    """A rule's `code` param: the digest of its script and of the probeinterp modules and data the script
    imports (core.provenance), so that a change of the code reruns the rule's jobs (the params trigger), as
    a change of their inputs or settings does. Snakemake's own code trigger reads the script alone."""
    return code_digest(Path(workflow.basedir) / "workflow" / "scripts" / script)


def get_scene(wildcards):
    """The validated scene of the `scene` wildcard; an unconfigured name is a clear error."""
    if wildcards.scene not in SCENES:
        raise ValueError(
            f"unknown scene '{wildcards.scene}': the config lists {', '.join(SCENES)} "
            f"(add it to `scenes:` and create {config['scenes_dir']}/{wildcards.scene}.yaml)"
        )
    return SCENES[wildcards.scene]


def training_priority(wildcards):
    """Longest training first (it scales with the grid's size): the heaviest scene's grid, dataset and CNNs
    start early, so no lone training is left at the end while the whole-machine speed jobs wait."""
    return 100 + len(get_scene(wildcards).positions("grid"))


def capture_priority(wildcards):
    return training_priority(wildcards) if wildcards.capture_set.startswith("grid") or wildcards.capture_set == "probes" else 0


def get_capture_params(wildcards):
    """Only what this capture set depends on: a config change re-renders the sets it affects, no others
    (its `scene`, what the capture loads its scene under, is get_scene_config's of the set)."""
    return capture_params(wildcards.capture_set, config, wildcards.scene)


def get_scene_config(*capture_sets):
    """A `scene` param, the config a job's script loads its scenes under (load_scene): of the config, only
    what the positions of `capture_sets` (probes, points, grid, heldout) are drawn from, so that an edit of
    grid_subsample or heldout re-runs only the jobs that use the grid or the held-out set (of a job's own
    scene: grid_subsample_by_scene)."""
    return lambda wildcards: pi_config.scene_config(config, capture_sets, wildcards.get("scene"))


def get_scene_file(wildcards):
    return str(get_scene(wildcards).path)


def get_grid_shards(wildcards):
    get_scene(wildcards)
    return expand("results/{scene}/{shard}", scene=wildcards.scene, shard=GRID_SHARDS)


def get_training_inputs(wildcards):
    """A model's training data: the packed dataset, and for CNN3 the warps of its probes."""
    inputs = {"dataset": f"results/{get_scene(wildcards).name}/dataset.npz"}
    if wildcards.model in DEPTH_AWARE:
        inputs["reprojected"] = f"results/{wildcards.scene}/reprojected.npz"
    return inputs


def get_training_options(wildcards):
    """The `training` section without the per-model settings: what every training job shares."""
    return {key: value for key, value in config["training"].items() if key not in MODELS}


def get_model_settings(wildcards):
    """Training settings of one model: the config's, with the scene's own width where it sets one."""
    settings = dict(config["training"][wildcards.model])
    settings.update(get_scene(wildcards).spec.get("models", {}).get(wildcards.model, {}))
    return settings


def get_snapshot_epoch(wildcards):
    """The epoch whose weights a pruned variant continues from: as many epochs before the end as it trains."""
    return get_model_settings(wildcards)["epochs"] - config["compression"]["pruning"]["epochs"]


def get_study_settings(wildcards):
    """A study model's training settings: the default run's, as its study setting changes them."""
    if wildcards.setting not in config["study"]["settings"]:
        raise ValueError(f"unknown study setting '{wildcards.setting}' (study.settings: "
                         f"{', '.join(config['study']['settings']) or 'none'})")
    return pi_config.study_settings(config, wildcards.setting, get_model_settings(wildcards))


def get_study_training_inputs(wildcards):
    """A study model's training data: the default run's, or the study capture its setting trains on."""
    inputs = get_training_inputs(wildcards)
    capture = pi_config.study_capture(config, wildcards.setting)
    if capture is None:
        return inputs
    folder = f"results/{wildcards.scene}/study/captures/{capture}"
    return {name: f"{folder}/{Path(path).name}" for name, path in inputs.items()}


def get_study_capture_params(wildcards):
    return capture_params(wildcards.capture_set, pi_config.study_capture_config(config, wildcards.study_capture))


def get_study_grid_shards(wildcards):
    get_scene(wildcards)
    return expand("results/{scene}/study/captures/{study_capture}/{shard}", shard=GRID_SHARDS, **wildcards)


def get_study_scene_config(wildcards):
    """pack_dataset's `scene` param for a study capture: its grid subsampling (get_scene_config)."""
    return pi_config.scene_config(pi_config.study_capture_config(config, wildcards.study_capture), ["grid"])


def get_probe_study_probes(wildcards):
    """The probe study's probes of a scene, one capture a scale (PROBE_STUDY_SCALES): the default capture's,
    then the finer study captures'."""
    scene = get_scene(wildcards).name
    return [f"results/{scene}/probes"] + [
        f"results/{scene}/study/captures/{pi_config.probe_study_capture(config, scale)}/probes"
        for scale in PROBE_STUDY_SCALES[1:]]


def get_study_runs():
    """Every study model with the files its table row is made of: its scores and training summary, and the
    scene's own tables that hold IDW's and the noise floor's scores at the same points."""
    return [
        {
            "scene": scene, "setting": setting, "model": model,
            "scores": f"results/{scene}/study/{setting}/{model}_scores.csv",
            "summary": f"results/{scene}/study/{setting}/{model}_summary.json",
            "point_tables": {metric: f"results/{scene}/tables/{metric}.csv" for metric in TABLE_METRICS},
            "heldout_points": f"results/{scene}/tables/heldout_points.csv",
        }
        for scene, setting, model in pi_config.study_runs(config)
    ]


def get_study_inputs(wildcards):
    runs = get_study_runs()
    return [path for run in runs for path in (run["scores"], run["summary"], *run["point_tables"].values(),
                                              run["heldout_points"])]


def get_variant_settings(wildcards):
    """A variant's training settings: its model's, with the variant's width."""
    return dict(config["training"][wildcards.model], width=int(wildcards.width))


def get_variant_tables():
    return [
        f"results/{v['scene']}/tables/variants/{v['model']}_w{v['width']}_h{v['height']}.csv"
        for v in config["speed"]["variants"]
    ]


def get_all_method_inputs(wildcards):
    get_scene(wildcards)
    return {
        "models": expand("results/{scene}/models/{model}.pt", scene=wildcards.scene, model=MODELS),
        "probes": f"results/{wildcards.scene}/probes",
        "triangulation": f"results/{wildcards.scene}/triangulation.json",
    }


def get_compression_table():
    """The compression table where the config asks for compressed variants, else nothing."""
    return ["results/tables/compression.csv"] if COMPRESSION_VARIANTS else []


def get_probe_study_table():
    """The probe study's table where the config runs it (its finer probes are trade-off points), else nothing."""
    return ["results/tables/probe_study.csv"] if PROBE_STUDY_SCENES else []


def get_compression_inputs(wildcards):
    """Each compressed model's files: its torch model and ONNX export, and the variants the config asks for."""
    scene = get_scene(wildcards).name
    inputs = {}
    for model in COMPRESSED_MODELS:
        inputs[f"{model}_model"] = f"results/{scene}/models/{model}.pt"
        inputs[f"{model}_onnx"] = f"results/{scene}/models/{model}.onnx"
        if "int8" in COMPRESSION_VARIANTS:
            inputs[f"{model}_int8"] = f"results/{scene}/models/{model}_int8.onnx"
        if "pruned" in COMPRESSION_VARIANTS:
            inputs[f"{model}_pruned"] = f"results/{scene}/models/compressed/{model}_pruned.pt"
    return inputs


def get_planes(wildcards) -> dict[str, float]:
    """A volume scene's stack of planes: plane name (level<k>) -> the height of the training grid's level k."""
    heights = plane_heights(get_scene(wildcards).positions("grid").values())
    return {f"level{k}": height for k, height in enumerate(heights)}


def get_plane_models(wildcards):
    return expand("results/{scene}/planes/{plane}/{model}.pt", scene=wildcards.scene, plane=get_planes(wildcards),
                  model=STACKED_MODEL)


def get_table_inputs(wildcards):
    """One table's per-scene files: every scene's, or for the stack of planes and the probe study the scenes
    each is run for."""
    scenes = {"stack": STACK_SCENES, "probe_study": PROBE_STUDY_SCENES}.get(wildcards.table, SCENES)
    return expand("results/{scene}/tables/{table}.csv", scene=scenes, table=wildcards.table)


def get_viewer_scene_inputs(wildcards):
    """What a scene's viewer assets are made of: truths, predictions and metrics at A-D and the held-out
    points, the triangulation and the render loop's frames."""
    scene = get_scene(wildcards).name
    return {
        "triangulation": f"results/{scene}/triangulation.json",
        "truth": f"results/{scene}/points",
        "predictions": expand("results/{scene}/predictions/{method}/{point}.exr", scene=scene, method=METHODS,
                              point=POINTS),
        "heldout": f"results/{scene}/heldout",
        "heldout_predictions": f"results/{scene}/heldout_predictions",
        "tables": expand("results/{scene}/tables/{metric}.csv", scene=scene, metric=TABLE_METRICS),
        "heldout_points": f"results/{scene}/tables/heldout_points.csv",
        "loop_frames": f"results/{scene}/speed/loop_frames.npz",
    }


def get_final_outputs():
    return [
        "results/figures/triangulation.png",
        "results/figures/scenes.png",
        "results/figures/loss_curves.png",
        "results/tables/loss.csv",
        "results/tables/training_time.csv",
        *expand("results/tables/{table}.csv", table=[*TABLE_METRICS, "heldout", "heldout_points", "coverage"]),
        "results/tables/paper_comparison.csv",
        *(["results/figures/error_by_height.png"] if VOLUME_SCENES else []),
        *(["results/tables/stack.csv"] if STACK_SCENES else []),
        *get_probe_study_table(),
        "results/figures/predictions.png",
        "results/figures/error_maps.png",
        *expand("results/tables/{table}.csv", table=["timing", "fps", "smoothness", "tradeoff"]),
        *get_compression_table(),
        "results/figures/tradeoff.png",
        "results/figures/smoothness.png",
        *expand("results/{scene}/models/{model}.onnx", scene=SCENES, model=MODELS),
        *expand("results/{scene}/models/probe_meshes.json", scene=SCENES),
        *expand("results/{scene}/prefiltered/{method}/{point}.cube.exr", scene=SCENES, method=PREFILTER_METHODS,
                point=POINTS),
        "results/viewer/index.html",
        *(["results/tables/cnn_study.csv", "results/figures/cnn_study.png"] if config["study"]["settings"] else []),
    ]
