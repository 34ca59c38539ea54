from snakemake.utils import min_version

import probeinterp.config as pi_config

min_version("9.0")

# Validate the config and every scene file before any job is scheduled: a bad key fails here, by name.
config.update(pi_config.validate_config(config, "config"))
SCENES = {name: pi_config.load_scene(name, config) for name in config["scenes"]}
GRID_SHARDS = [f"grid-{i:02d}" for i in range(config["capture"]["grid_shards"])]
CONDA_ENV = "../../environment.yml"


wildcard_constraints:
    scene="[A-Za-z0-9_]+",
    capture_set="probes|points|heldout|grid-[0-9]+",


def get_scene(wildcards):
    """The validated scene of the `scene` wildcard; an unconfigured name is a clear error."""
    if wildcards.scene not in SCENES:
        raise ValueError(
            f"unknown scene '{wildcards.scene}': the config lists {', '.join(SCENES)} "
            f"(add it to `scenes:` and create {config['scenes_dir']}/{wildcards.scene}.yaml)"
        )
    return SCENES[wildcards.scene]


def get_scene_file(wildcards):
    return str(get_scene(wildcards).path)


def get_grid_shards(wildcards):
    get_scene(wildcards)
    return expand("results/{scene}/{shard}", scene=wildcards.scene, shard=GRID_SHARDS)


def get_final_outputs():
    return [
        "results/figures/triangulation.png",
        "results/figures/scenes.png",
        *expand("results/{scene}/{capture_set}", scene=SCENES, capture_set=["probes", "heldout", *GRID_SHARDS]),
    ]
