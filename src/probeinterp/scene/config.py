"""Pipeline config and scene files: schema validation (with defaults) and the positions a scene defines."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import yaml
from matplotlib.path import Path as PolygonPath
from scipy.spatial import cKDTree

from ..core.names import MODELS
from .placement import Placed, free_space, place_objects
from .triangulation import AXIS_NAMES, DEGENERATE, SIMPLEX_NAMES, to_world

SCHEMAS = resources.files(__package__) / "schemas"  # shipped inside the package
POINT_NAMES = ("A", "B", "C", "D")
# Held-out points keep at least this many training-grid spacings (spacing x grid_subsample, the smaller
# axis) from every probe and every training-grid point: a held-out point next to a probe or a training
# sample would score what was stored, not what was interpolated.
HELDOUT_MIN_SPACINGS = 0.25
HELDOUT_ROUNDS = 100  # rounds of rejection sampling, each of 4 x heldout.count uniform candidates
TRAINING_POINTS = ("A", "B")  # members of the training grid; C and D are not
CAPTURE_SETS = ("probes", "points", "grid", "heldout")


class ConfigError(ValueError):
    """A config or scene file that fails validation; the message names the file and the key."""


def _validator_filling_defaults():
    """jsonschema's documented recipe: a validator that also inserts each property's `default`."""
    base = jsonschema.Draft202012Validator

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, sub in properties.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from base.VALIDATORS["properties"](validator, properties, instance, schema)

    return jsonschema.validators.extend(base, {"properties": set_defaults})


_Validator = _validator_filling_defaults()


def validate(data: dict, schema_name: str, source: str) -> dict:
    """Validate `data` against the package's schemas/<schema_name>, fill defaults, return a validated copy."""
    schema = yaml.safe_load((SCHEMAS / schema_name).read_text())
    data = copy.deepcopy(data) if data is not None else {}
    errors = sorted(_Validator(schema).iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"  {'.'.join(map(str, e.absolute_path)) or '<top level>'}: {e.message}" for e in errors]
        raise ConfigError(f"{source}: invalid {schema_name.split('.')[0]}:\n" + "\n".join(lines))
    return data


def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({err})") from err


def load_config(path: str | Path) -> dict:
    return validate_config(read_yaml(path), str(path))


def validate_config(config: dict, source: str = "config") -> dict:
    config = validate(config, "config.schema.yaml", source)
    height, width = config["render"]["height"], config["render"]["width"]
    if width != 2 * height:
        raise ConfigError(f"{source}: render.width ({width}) must be twice render.height ({height})")
    for k, variant in enumerate(config["speed"]["variants"]):
        if variant["scene"] not in config["scenes"]:
            raise ConfigError(f"{source}: speed.variants.{k}.scene: '{variant['scene']}' is not in scenes")
        if height % variant["height"]:
            raise ConfigError(f"{source}: speed.variants.{k}.height: {variant['height']} does not divide "
                              f"render.height {height}")
    for name in config["grid_subsample_by_scene"]:
        if not (Path(config["scenes_dir"]) / f"{name}.yaml").is_file():
            raise ConfigError(f"{source}: grid_subsample_by_scene: '{name}' names no scene file in "
                              f"{config['scenes_dir']}/")
    pruning_epochs = config["compression"]["pruning"]["epochs"]
    for model in MODELS:  # every model keeps a snapshot that many epochs before its end
        if config["training"][model]["epochs"] <= pruning_epochs:
            raise ConfigError(f"{source}: compression.pruning.epochs ({pruning_epochs}) must be below "
                              f"training.{model}.epochs ({config['training'][model]['epochs']})")
    roughness = config["engine"]["roughness"]
    if any(b <= a for a, b in zip(roughness, roughness[1:])):
        raise ConfigError(f"{source}: engine.roughness: {roughness} must increase strictly (one mip level each)")
    _check_study(config, source)
    for scene in config["probe_study"]["scenes"]:
        if scene not in config["scenes"]:
            raise ConfigError(f"{source}: probe_study.scenes: '{scene}' is not in scenes (the study scores at its "
                              f"held-out points)")
    return config


STUDY_FACTORS = {"epochs_factor": "epochs", "width_factor": "width"}  # a study setting's relative changes
# A study setting's changes to what its models train on rather than how: such a setting trains on a capture
# of its own (the probes and the training grid at that map height or grid subsampling, study_capture_config).
STUDY_CAPTURE_FACTORS = ("map_height", "grid_subsample")
STUDY_SELECTORS = ("models", "scenes")  # which of the study's models and scenes a setting trains (default: all)


def _check_study(config: dict, source: str) -> None:
    """The study's scenes are configured ones and each setting's options exist for the models it trains."""
    study = config["study"]
    for scene in study["scenes"]:
        if scene not in config["scenes"]:
            raise ConfigError(f"{source}: study.scenes: '{scene}' is not in scenes (the study trains on its captures)")
        if scene in config["grid_subsample_by_scene"]:  # a study capture's grid is one for all its scenes
            raise ConfigError(f"{source}: study.scenes: '{scene}' has a grid_subsample_by_scene entry; the study's "
                              f"grid settings are relative to grid_subsample")
    for name, setting in study["settings"].items():
        for scene in setting.get("scenes", []):
            if scene not in study["scenes"]:
                raise ConfigError(f"{source}: study.settings.{name}.scenes: '{scene}' is not in study.scenes")
        for model in setting.get("models", study["models"]):
            if model not in study["models"]:
                raise ConfigError(f"{source}: study.settings.{name}.models: '{model}' is not in study.models")
            allowed = set(config["training"][model]) | set(STUDY_FACTORS) | set(STUDY_CAPTURE_FACTORS)
            unknown = sorted(set(setting) - set(STUDY_SELECTORS) - allowed)
            if unknown:
                raise ConfigError(f"{source}: study.settings.{name}: {model} has no option {', '.join(unknown)} "
                                  f"(limit the setting with `models:`)")
        height = config["render"]["height"]
        if setting.get("map_height", height) % height:
            raise ConfigError(f"{source}: study.settings.{name}.map_height: {setting['map_height']} is not a multiple "
                              f"of render.height {height} (its maps are scored box-filtered to the truth's size)")


def study_runs(config: dict) -> list[tuple[str, str, str]]:
    """Every (scene, setting, model) the study trains."""
    study = config["study"]
    return [(scene, name, model) for scene in study["scenes"] for name, setting in study["settings"].items()
            if scene in setting.get("scenes", study["scenes"]) for model in setting.get("models", study["models"])]


def study_settings(config: dict, setting: str, base: dict) -> dict:
    """A model's training settings in study setting `setting`: `base` (what the default run trains it with)
    changed as the setting says, with the study's validation split and patience."""
    changes = {key: value for key, value in config["study"]["settings"][setting].items()
               if key not in STUDY_SELECTORS and key not in STUDY_CAPTURE_FACTORS}
    settings = dict(base, validation=config["study"]["validation"], patience=config["study"]["patience"])
    for factor, key in STUDY_FACTORS.items():
        if factor in changes:
            settings[key] = max(1, round(settings[key] * changes.pop(factor)))
    return settings | changes


def study_capture(config: dict, setting: str) -> str | None:
    """The name of the capture study setting `setting` trains on (h<map height>_g<grid_subsample>), or None
    where that is the default run's."""
    changes = config["study"]["settings"][setting]
    height = changes.get("map_height", config["render"]["height"])
    subsample = changes.get("grid_subsample", config["grid_subsample"])
    if (height, subsample) == (config["render"]["height"], config["grid_subsample"]):
        return None
    return _capture_name(height, subsample)


def _capture_name(height: int, subsample: int) -> str:
    """A study capture's name, h<map height>_g<grid_subsample>, which study_capture_config reads back."""
    return f"h{height}_g{subsample}"


def study_captures(config: dict) -> list[str]:
    """Every capture of its own that a study setting trains on (study_capture), and the probe study's finer
    probes (probe_study_capture), each once."""
    trained = {name for setting in config["study"]["settings"] if (name := study_capture(config, setting)) is not None}
    study = config["probe_study"]
    return sorted(trained | {probe_study_capture(config, scale) for scale in study["scales"] if study["scenes"]})


def probe_study_capture(config: dict, scale: int) -> str:
    """The study capture (study_capture_config) whose probes the probe study's `scale` reads: the map height
    times scale, at the default grid (which its probes do not depend on)."""
    return _capture_name(scale * config["render"]["height"], config["grid_subsample"])


def study_capture_config(config: dict, capture: str) -> dict:
    """The config study capture `capture` (h<map height>_g<grid_subsample>) renders and packs under: the
    default config at that map height (the width twice it) and grid subsampling, everything else as it is."""
    height, _, subsample = capture.removeprefix("h").partition("_g")
    changed = copy.deepcopy(config)
    changed["render"] |= {"height": int(height), "width": 2 * int(height)}
    changed["grid_subsample"] = int(subsample)
    changed["grid_subsample_by_scene"] = {}  # the capture's name is its grid, in every scene
    return changed


@dataclass(frozen=True)
class Scene:
    """A validated scene file plus the capture positions it defines under a given config.

    A scene varies in what its ROI declares: a plane at one height (`roi.height`; coordinates x, z) or a
    volume, the polygons times a height range (`roi.height_range`; coordinates x, y, z). Probes, the
    training grid, points A-D and held-out points are coordinates of that dimension; `positions` gives them
    in the world. Loaded without grid_subsample (see scene_config) a scene has no training grid, and without
    heldout.* no held-out set: asking for one is a ConfigError."""

    name: str
    path: Path
    spec: dict
    grid_subsample: int | None = None
    heldout_count: int | None = None
    heldout_seed: int | None = None

    def _require(self, setting: str, value, needed_for: str) -> None:
        if value is None:
            raise ConfigError(f"{self.path}: no {needed_for}: the scene was loaded without {setting} (scene_config)")

    @property
    def dimension(self) -> int:
        """2 for a planar ROI, 3 for a volume."""
        return 3 if "height_range" in self.spec["roi"] else 2

    @property
    def height_range(self) -> tuple[float, float]:
        """Lowest and highest height of the ROI (equal in a plane)."""
        roi = self.spec["roi"]
        low, high = roi["height_range"] if self.dimension == 3 else (roi["height"], roi["height"])
        return float(low), float(high)

    def to_world(self, coordinates) -> np.ndarray:
        """World positions (n, 3), x, y, z, of coordinates (n, dimension); a plane's at its height."""
        return to_world(coordinates, self.dimension, self.height_range[0])

    @property
    def exposure(self) -> float:
        return float(self.spec["exposure"])

    @cached_property
    def roi_polygons(self) -> list[np.ndarray]:
        return [np.asarray(p, dtype=np.float64) for p in self.spec["roi"]["polygons"]]

    @cached_property
    def roi_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest coordinates of the ROI: x, z (and the height range's y in a volume)."""
        stacked = np.concatenate(self.roi_polygons)
        lo, hi = stacked.min(axis=0), stacked.max(axis=0)
        if self.dimension == 3:
            (y0, y1) = self.height_range
            lo, hi = np.array([lo[0], y0, lo[1]]), np.array([hi[0], y1, hi[1]])
        return lo, hi

    def in_roi(self, coordinates: np.ndarray) -> np.ndarray:
        """Which coordinates (n, dimension) lie in the ROI polygons (and, in a volume, its height range)."""
        coordinates = np.asarray(coordinates, dtype=np.float64).reshape(-1, self.dimension)
        xz = coordinates[:, [0, -1]]
        inside = np.zeros(len(xz), dtype=bool)
        for polygon in self.roi_polygons:
            inside |= PolygonPath(polygon).contains_points(xz)
        if self.dimension == 3:
            low, high = self.height_range
            inside &= (coordinates[:, 1] >= low) & (coordinates[:, 1] <= high)
        return inside

    @cached_property
    def probes(self) -> dict[str, np.ndarray]:
        """Explicit probe positions, then every probe grid block's (a regular lattice from min to max)."""
        coordinates = [np.asarray(p, dtype=np.float64) for p in self.spec["probes"].get("positions", [])]
        for block in self.spec["probes"].get("grids", []):
            axes = [np.linspace(a, b, n) for a, b, n in zip(block["min"], block["max"], block["counts"])]
            coordinates.extend(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes)))
        return {f"P{i:02d}": p for i, p in enumerate(coordinates)}

    @cached_property
    def grid(self) -> dict[str, np.ndarray]:
        """Training-grid points: lattice origin + k * grid_subsample * spacing, inside the ROI."""
        self._require("grid_subsample", self.grid_subsample, "training grid")
        return self._lattice(self.grid_subsample)

    @cached_property
    def full_grid(self) -> dict[str, np.ndarray]:
        """The scene's own grid (grid_subsample 1), which the geometry keeps free whatever the config."""
        return self._lattice(1)

    def _lattice(self, subsample: int) -> dict[str, np.ndarray]:
        origin = np.asarray(self.spec["grid"]["origin"], dtype=np.float64)
        step = np.asarray(self.spec["grid"]["spacing"], dtype=np.float64) * subsample
        lo, hi = self.roi_bounds
        i_range = [np.arange(np.ceil((lo[k] - origin[k]) / step[k]), np.floor((hi[k] - origin[k]) / step[k]) + 1)
                   for k in range(self.dimension)]
        lattice = origin + np.stack(np.meshgrid(*i_range, indexing="ij"), -1).reshape(-1, self.dimension) * step
        lattice = lattice[self.in_roi(lattice)]
        return {f"G{i:04d}": p for i, p in enumerate(lattice)}

    @cached_property
    def points(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(self.spec["points"][name], dtype=np.float64) for name in POINT_NAMES}

    @cached_property
    def objects(self) -> list[Placed]:
        """The scene file's procedural objects, seeded; none over a probe, a point A-D or a point of the
        full training grid (so the geometry does not depend on grid_subsample)."""
        keep_free = np.array([p for s in ("probes", "points", "full_grid") for p in getattr(self, s).values()])
        return place_objects(self.spec["geometry"], self.to_world(keep_free))

    @property
    def heldout_min_distance(self) -> float:
        """How far a held-out point stays from every probe and training-grid point (in its coordinates)."""
        step = np.asarray(self.spec["grid"]["spacing"], dtype=np.float64) * self.grid_subsample
        return HELDOUT_MIN_SPACINGS * float(step.min())

    @cached_property
    def heldout(self) -> dict[str, np.ndarray]:
        """Uniform random ROI points (rejection sampling over the ROI bounds, seeded) outside every object
        and at least `heldout_min_distance` from every probe and training-grid point. Raises ConfigError
        when HELDOUT_ROUNDS rounds do not find heldout.count of them."""
        self._require("heldout", self.heldout_count, "held-out set")
        rng = np.random.default_rng(self.heldout_seed)
        lo, hi = self.roi_bounds
        keep_away = cKDTree(np.array([*self.probes.values(), *self.grid.values()]))
        min_distance = self.heldout_min_distance
        per_round = 4 * self.heldout_count
        found: list[np.ndarray] = []
        for _round in range(HELDOUT_ROUNDS):
            if len(found) >= self.heldout_count:
                break
            candidates = rng.uniform(lo, hi, size=(per_round, self.dimension))
            candidates = candidates[self.in_roi(candidates)]
            candidates = candidates[free_space(self.objects, self.to_world(candidates))]
            distance, _ = keep_away.query(candidates)
            found.extend(candidates[distance >= min_distance])
        if len(found) < self.heldout_count:
            step = np.asarray(self.spec["grid"]["spacing"], dtype=np.float64) * self.grid_subsample
            raise ConfigError(
                f"{self.path}: heldout: found only {len(found)} of heldout.count = {self.heldout_count} random "
                f"ROI points outside every object and at least {min_distance:.4g} ({HELDOUT_MIN_SPACINGS} x "
                f"training-grid spacing {step.min():.4g} = grid.spacing {self.spec['grid']['spacing']} x "
                f"grid_subsample {self.grid_subsample}) from every one of the {len(self.probes)} probes and "
                f"{len(self.grid)} training-grid points, in {HELDOUT_ROUNDS} rounds of {per_round} candidates "
                f"(seed {self.heldout_seed}); lower heldout.count in the config, or leave more room between "
                f"the probes")
        return {f"H{i:03d}": p for i, p in enumerate(found[: self.heldout_count])}

    def positions(self, capture_set: str) -> dict[str, np.ndarray]:
        """Named 3-D positions (x, height, z) of one capture set: probes, points, grid or heldout."""
        if capture_set not in CAPTURE_SETS:
            raise KeyError(capture_set)
        named = getattr(self, capture_set)  # only this set's: a scene may be loaded without the grid's settings
        return {name: self.to_world(p)[0] for name, p in named.items()}

    @property
    def tolerance(self) -> float:
        lo, hi = self.roi_bounds
        return 1e-6 * float(np.max(hi - lo))

    def coordinate_keys(self) -> dict[str, list]:
        """Every key of the scene file that holds coordinates (or per-axis values), by its dotted name."""
        spec = self.spec
        keys = {f"probes.positions.{k}": p for k, p in enumerate(spec["probes"].get("positions", []))}
        for k, block in enumerate(spec["probes"].get("grids", [])):
            keys.update({f"probes.grids.{k}.{field}": block[field] for field in ("min", "max", "counts")})
        keys.update({f"grid.{field}": spec["grid"][field] for field in ("origin", "spacing")})
        keys.update({f"points.{name}": spec["points"][name] for name in POINT_NAMES})
        return keys

    def check(self) -> None:
        """Semantic checks a schema cannot express; raises ConfigError naming the scene file and key. The
        training grid's and the held-out set's are made where the scene was loaded with their settings."""
        where = f"{self.path}"
        d = self.dimension
        axes = ", ".join(AXIS_NAMES[d])
        kind = "a volume (roi.height_range)" if d == 3 else "planar (roi.height)"
        for key, value in self.coordinate_keys().items():
            if len(value) != d:
                raise ConfigError(f"{where}: {key}: {value} has {len(value)} values; the scene is {kind}, so "
                                  f"it needs {d} ({axes})")
        low, high = self.height_range
        if d == 3 and not low < high:
            raise ConfigError(f"{where}: roi.height_range: {[low, high]} must rise (a flat range is roi.height)")
        probes = np.array(list(self.probes.values()))
        if len(probes) < d + 1:
            raise ConfigError(f"{where}: probes: need at least {d + 1} probes for {SIMPLEX_NAMES[d]}, got {len(probes)}")
        dist = np.linalg.norm(probes[:, None] - probes[None], axis=-1)
        np.fill_diagonal(dist, np.inf)
        if dist.min() <= self.tolerance:
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            raise ConfigError(f"{where}: probes: P{i:02d} and P{j:02d} are at the same position {probes[i].tolist()}")
        centred = probes - probes.mean(axis=0)
        if np.linalg.matrix_rank(centred, tol=self.tolerance * len(probes)) < d:
            needs = "a volume: put probes at more than one height" if d == 3 else "area"
            raise ConfigError(f"{where}: probes: all probes are {DEGENERATE[d]}; {SIMPLEX_NAMES[d]} need {needs}")
        grid = None if self.grid_subsample is None else np.array(list(self.grid.values()))
        if grid is not None and len(grid) == 0:
            raise ConfigError(f"{where}: grid: no training-grid point falls inside the ROI")
        for name, xz in self.points.items():
            if not self.in_roi(xz)[0]:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} is outside the ROI "
                                  f"{'polygons and height range' if d == 3 else 'polygons'}")
            on_grid = grid is not None and np.linalg.norm(grid - xz, axis=1).min() <= self.tolerance
            if grid is not None and name in ("A", "B") and not on_grid:
                raise ConfigError(
                    f"{where}: points.{name}: {xz.tolist()} is not on the training grid "
                    f"(origin {self.spec['grid']['origin']}, spacing {self.spec['grid']['spacing']} "
                    f"x grid_subsample {self.grid_subsample})")
            if name in ("C", "D") and on_grid:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} is a training-grid point; C and D must not be")
            if np.linalg.norm(probes - xz, axis=1).min() <= self.tolerance:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} coincides with a probe")
        if self.heldout_count is not None:
            self.heldout  # noqa: B018 -- sampled now, so a config that cannot meet its distance fails at load


def grid_subsample(config: dict, scene: str) -> int:
    """The grid subsampling of one scene: its entry in grid_subsample_by_scene, else grid_subsample."""
    return config.get("grid_subsample_by_scene", {}).get(scene, config.get("grid_subsample"))


def scene_config(config: dict, capture_sets=(), scene: str | None = None) -> dict:
    """What load_scene reads of a validated config, for a job that uses the positions of `capture_sets`
    (of CAPTURE_SETS): the scene files' folder, grid_subsample for the training grid or the held-out set (kept
    away from the grid), heldout.* for the held-out set. Probes and points A-D come from the scene file
    alone. A workflow job's params hold this, so that a config edit re-runs only the jobs it affects: a job of
    one `scene` gets that scene's grid_subsample alone, a job of several scenes the per-scene ones too."""
    unknown = set(capture_sets) - set(CAPTURE_SETS)
    if unknown:
        raise ValueError(f"scene_config: unknown capture sets {sorted(unknown)} (known: {', '.join(CAPTURE_SETS)})")
    part = {"scenes_dir": config["scenes_dir"]}
    if {"grid", "heldout"} & set(capture_sets):
        if scene is not None:
            part["grid_subsample"] = grid_subsample(config, scene)
        else:
            part["grid_subsample"] = config["grid_subsample"]
            if config.get("grid_subsample_by_scene"):
                part["grid_subsample_by_scene"] = config["grid_subsample_by_scene"]
    if "heldout" in capture_sets:
        part["heldout"] = config["heldout"]
    return part


def load_scene(name: str, config: dict) -> Scene:
    """Load, validate and check `<scenes_dir>/<name>.yaml` under a validated config, or under the part of one
    that scene_config picks (without grid_subsample, no training grid; without heldout, no held-out set)."""
    path = Path(config["scenes_dir"]) / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in Path(config["scenes_dir"]).glob("*.yaml"))
        raise ConfigError(f"scene '{name}': no file {path} (scenes available: {', '.join(known) or 'none'})")
    spec = validate(read_yaml(path), "scene.schema.yaml", str(path))
    xml = spec["geometry"].get("mitsuba_xml")
    if xml is not None:
        xml_path = (path.parent / xml).resolve()
        if not xml_path.is_file():
            raise ConfigError(f"{path}: geometry.mitsuba_xml: no such file {xml_path}")
        spec["geometry"]["mitsuba_xml"] = str(xml_path)
    heldout = config.get("heldout", {})
    scene = Scene(name=name, path=path, spec=spec, grid_subsample=grid_subsample(config, name),
                  heldout_count=heldout.get("count"), heldout_seed=heldout.get("seed"))
    scene.check()
    return scene
