"""Pipeline config and scene files: schema validation (with defaults) and the positions a scene defines."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import jsonschema
import numpy as np
import yaml
from matplotlib.path import Path as PolygonPath
from scipy.spatial import cKDTree

from .placement import Placed, free_space, place_objects

REPO_ROOT = Path(__file__).resolve().parents[2]
SCHEMA_DIR = REPO_ROOT / "workflow" / "schemas"
POINT_NAMES = ("A", "B", "C", "D")
# Held-out points keep at least this many training-grid spacings (spacing x grid_subsample, the smaller
# axis) from every probe and every training-grid point: a held-out point next to a probe or a training
# sample would score what was stored, not what was interpolated.
HELDOUT_MIN_SPACINGS = 0.25
HELDOUT_ROUNDS = 100  # rounds of rejection sampling, each of 4 x heldout.count uniform candidates
TRAINING_POINTS = ("A", "B")  # members of the training grid; C and D are not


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
    """Validate `data` against workflow/schemas/<schema_name>, fill defaults, return a validated copy."""
    schema = yaml.safe_load((SCHEMA_DIR / schema_name).read_text())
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
    pruning_epochs = config["compression"]["pruning"]["epochs"]
    for model in ("cnn1", "cnn2", "cnn3"):  # every model keeps a snapshot that many epochs before its end
        if config["training"][model]["epochs"] <= pruning_epochs:
            raise ConfigError(f"{source}: compression.pruning.epochs ({pruning_epochs}) must be below "
                              f"training.{model}.epochs ({config['training'][model]['epochs']})")
    roughness = config["engine"]["roughness"]
    if any(b <= a for a, b in zip(roughness, roughness[1:])):
        raise ConfigError(f"{source}: engine.roughness: {roughness} must increase strictly (one mip level each)")
    return config


@dataclass(frozen=True)
class Scene:
    """A validated scene file plus the capture positions it defines under a given config."""

    name: str
    path: Path
    spec: dict
    grid_subsample: int
    heldout_count: int
    heldout_seed: int

    @property
    def height(self) -> float:
        return float(self.spec["roi"]["height"])

    @property
    def exposure(self) -> float:
        return float(self.spec["exposure"])

    @cached_property
    def roi_polygons(self) -> list[np.ndarray]:
        return [np.asarray(p, dtype=np.float64) for p in self.spec["roi"]["polygons"]]

    @cached_property
    def roi_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        stacked = np.concatenate(self.roi_polygons)
        return stacked.min(axis=0), stacked.max(axis=0)

    def in_roi(self, xz: np.ndarray) -> np.ndarray:
        xz = np.atleast_2d(xz)
        inside = np.zeros(len(xz), dtype=bool)
        for polygon in self.roi_polygons:
            inside |= PolygonPath(polygon).contains_points(xz)
        return inside

    @cached_property
    def probes(self) -> dict[str, np.ndarray]:
        xz = [np.asarray(p, dtype=np.float64) for p in self.spec["probes"].get("positions", [])]
        for block in self.spec["probes"].get("grids", []):
            (x0, z0), (x1, z1), (nx, nz) = block["min"], block["max"], block["counts"]
            gx, gz = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(z0, z1, nz), indexing="ij")
            xz.extend(np.stack([gx.ravel(), gz.ravel()], -1))
        return {f"P{i:02d}": p for i, p in enumerate(xz)}

    @cached_property
    def grid(self) -> dict[str, np.ndarray]:
        """Training-grid points: lattice origin + k * grid_subsample * spacing, inside the ROI."""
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
                   for k in range(2)]
        gi, gj = np.meshgrid(*i_range, indexing="ij")
        xz = origin + np.stack([gi.ravel(), gj.ravel()], -1) * step
        xz = xz[self.in_roi(xz)]
        return {f"G{i:04d}": p for i, p in enumerate(xz)}

    @cached_property
    def points(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(self.spec["points"][name], dtype=np.float64) for name in POINT_NAMES}

    @cached_property
    def objects(self) -> list[Placed]:
        """The scene file's procedural objects, seeded; none over a probe, a point A-D or a point of the
        full training grid (so the geometry does not depend on grid_subsample)."""
        keep_free = np.array([p for s in ("probes", "points", "full_grid") for p in getattr(self, s).values()])
        return place_objects(self.spec["geometry"], keep_free, self.height)

    @property
    def heldout_min_distance(self) -> float:
        """How far (x-z) a held-out point stays from every probe and training-grid point."""
        step = np.asarray(self.spec["grid"]["spacing"], dtype=np.float64) * self.grid_subsample
        return HELDOUT_MIN_SPACINGS * float(step.min())

    @cached_property
    def heldout(self) -> dict[str, np.ndarray]:
        """Uniform random ROI points (rejection sampling over the ROI bounds, seeded) outside every object
        and at least `heldout_min_distance` from every probe and training-grid point. Raises ConfigError
        when HELDOUT_ROUNDS rounds do not find heldout.count of them."""
        rng = np.random.default_rng(self.heldout_seed)
        lo, hi = self.roi_bounds
        keep_away = cKDTree(np.array([*self.probes.values(), *self.grid.values()]))
        min_distance = self.heldout_min_distance
        per_round = 4 * self.heldout_count
        found: list[np.ndarray] = []
        for _round in range(HELDOUT_ROUNDS):
            if len(found) >= self.heldout_count:
                break
            candidates = rng.uniform(lo, hi, size=(per_round, 2))
            candidates = candidates[self.in_roi(candidates)]
            candidates = candidates[free_space(self.objects, candidates, self.height)]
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
        xz = {"probes": self.probes, "points": self.points, "grid": self.grid, "heldout": self.heldout}[capture_set]
        return {name: np.array([p[0], self.height, p[1]]) for name, p in xz.items()}

    @property
    def tolerance(self) -> float:
        lo, hi = self.roi_bounds
        return 1e-6 * float(np.max(hi - lo))

    def check(self) -> None:
        """Semantic checks a schema cannot express; raises ConfigError naming the scene file and key."""
        where = f"{self.path}"
        probes = np.array(list(self.probes.values()))
        if len(probes) < 3:
            raise ConfigError(f"{where}: probes: need at least 3 probes for a triangulation, got {len(probes)}")
        dist = np.linalg.norm(probes[:, None] - probes[None], axis=-1)
        np.fill_diagonal(dist, np.inf)
        if dist.min() <= self.tolerance:
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            raise ConfigError(f"{where}: probes: P{i:02d} and P{j:02d} are at the same position {probes[i].tolist()}")
        centred = probes - probes.mean(axis=0)
        if np.linalg.matrix_rank(centred, tol=self.tolerance * len(probes)) < 2:
            raise ConfigError(f"{where}: probes: all probes are collinear; a triangulation needs area")
        grid = np.array(list(self.grid.values()))
        if len(grid) == 0:
            raise ConfigError(f"{where}: grid: no training-grid point falls inside the ROI")
        for name, xz in self.points.items():
            if not self.in_roi(xz)[0]:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} is outside the ROI polygons")
            on_grid = np.linalg.norm(grid - xz, axis=1).min() <= self.tolerance
            if name in ("A", "B") and not on_grid:
                raise ConfigError(
                    f"{where}: points.{name}: {xz.tolist()} is not on the training grid "
                    f"(origin {self.spec['grid']['origin']}, spacing {self.spec['grid']['spacing']} "
                    f"x grid_subsample {self.grid_subsample})")
            if name in ("C", "D") and on_grid:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} is a training-grid point; C and D must not be")
            if np.linalg.norm(probes - xz, axis=1).min() <= self.tolerance:
                raise ConfigError(f"{where}: points.{name}: {xz.tolist()} coincides with a probe")
        self.heldout  # noqa: B018 -- sampled now, so a config that cannot meet its distance fails at load


def load_scene(name: str, config: dict) -> Scene:
    """Load, validate and check `<scenes_dir>/<name>.yaml` under a validated config."""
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
    scene = Scene(name=name, path=path, spec=spec, grid_subsample=config["grid_subsample"],
                  heldout_count=config["heldout"]["count"], heldout_seed=config["heldout"]["seed"])
    scene.check()
    return scene
