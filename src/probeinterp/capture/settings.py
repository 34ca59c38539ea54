"""What each capture job of the workflow renders, and the config keys its panoramas depend on."""
from __future__ import annotations

from ..scene.config import scene_config

EVALUATION_SETS = ("points", "heldout")  # rendered twice: the ground truth and an independent repeat
REPEAT_SUFFIX = "-repeat"


def capture_settings(capture_set: str, render: dict, grid_shards: int) -> dict:
    """What one capture job renders: `capture_set` is probes, points, heldout, grid-NN (one training-grid
    shard) or points-repeat / heldout-repeat, the evaluation points rendered again with an independent seed
    (their difference to the ground truth is the noise floor). Evaluation points get `render.evaluation_spp`
    (default: `render.spp`) times the scene's `render.evaluation_spp_scale` (default: its `spp_scale`), so
    that their noise floor lies well below the differences being compared."""
    name, repeat = capture_set.removesuffix(REPEAT_SUFFIX), capture_set.endswith(REPEAT_SUFFIX)
    evaluation = name in EVALUATION_SETS
    if repeat and not evaluation:
        raise ValueError(f"capture set '{capture_set}': only {EVALUATION_SETS} have a repeat")
    kind, _, shard_index = name.partition("-")
    return {"capture_set": kind, "shard_index": int(shard_index) if shard_index else 0,
            "shard_count": grid_shards if shard_index else 1,
            "spp": render.get("evaluation_spp", render["spp"]) if evaluation else render["spp"],
            "evaluation": evaluation,
            # a different base seed gives every position other random numbers (seeds are per position)
            "seed": render["seed"] + 1 if repeat else render["seed"]}


def capture_params(capture_set: str, config: dict, scene: str | None = None) -> dict:
    """Everything one capture set's panoramas depend on besides the scene file: `render`, capture()'s
    keyword arguments, and `scene`, the config load_scene draws its positions from (scene_config: the grid's
    subsampling; for the held-out set also heldout.*, which keeps its distance from the grid). A capture
    job's params are exactly this, so a config change re-renders only the sets it affects."""
    render = config["render"]
    settings = capture_settings(capture_set, render, config["capture"]["grid_shards"])
    return {"render": {"height": render["height"], "max_depth": render["max_depth"], **settings},
            "scene": scene_config(config, [settings["capture_set"]], scene)}
