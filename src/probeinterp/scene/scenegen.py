"""Build a Mitsuba scene from a scene file: procedural primitives (seeded) or a Mitsuba XML file.

The generators are generic (a ground, an enclosure, groups of scattered or arrayed primitives, sky and
lights); what makes a forest a forest lives in its scene file.
"""
from __future__ import annotations

import numpy as np

from .config import ConfigError, Scene


def _material(color, emission=None) -> dict:
    """The material fields of a shape: a diffuse BSDF, plus an area emitter for light strips."""
    fields = {"bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(map(float, color))}}}
    if emission is not None:
        fields["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": list(map(float, emission))}}
    return fields


def _quad(mi, center, size_xz, facing_up: bool, color) -> dict:
    """A horizontal rectangle at `center` spanning size_xz, facing +y (floor) or -y (ceiling)."""
    angle = -90 if facing_up else 90
    to_world = (mi.ScalarTransform4f().translate(list(map(float, center)))
                .rotate([1, 0, 0], angle).scale([size_xz[0] / 2, size_xz[1] / 2, 1]))
    return {"type": "rectangle", "to_world": to_world, **_material(color)}


def _enclosure(mi, spec: dict) -> dict:
    """Floor, ceiling and four walls of an axis-aligned room, all facing inwards."""
    lo, hi = np.asarray(spec["min"], float), np.asarray(spec["max"], float)
    mid, ext = (lo + hi) / 2, hi - lo
    walls = {
        "floor": _quad(mi, [mid[0], lo[1], mid[2]], [ext[0], ext[2]], True, spec["floor_color"]),
        "ceiling": _quad(mi, [mid[0], hi[1], mid[2]], [ext[0], ext[2]], False, spec["ceiling_color"]),
    }
    # (centre, rotation about y that turns the rectangle's +z normal inwards, half-width along the wall)
    sides = [([mid[0], mid[1], lo[2]], 0, ext[0]), ([mid[0], mid[1], hi[2]], 180, ext[0]),
             ([lo[0], mid[1], mid[2]], 90, ext[2]), ([hi[0], mid[1], mid[2]], -90, ext[2])]
    for k, (centre, angle, width) in enumerate(sides):
        to_world = (mi.ScalarTransform4f().translate([float(c) for c in centre])
                    .rotate([0, 1, 0], angle).scale([width / 2, ext[1] / 2, 1]))
        walls[f"wall{k}"] = {"type": "rectangle", "to_world": to_world, **_material(spec["wall_color"])}
    return walls


def _primitive(mi, shape: str, base_xz, elevation: float, size, material: dict) -> dict:
    """One cube, cylinder or sphere whose bottom sits at `elevation`, with full extents `size` (x, y, z)."""
    sx, sy, sz = map(float, size)
    x, z = map(float, base_xz)
    if shape == "cube":
        to_world = mi.ScalarTransform4f().translate([x, elevation + sy / 2, z]).scale([sx / 2, sy / 2, sz / 2])
        return {"type": "cube", "to_world": to_world, **material}
    if shape == "cylinder":  # Mitsuba's cylinder runs along +z from 0 to 1 with radius 1, and must stay round
        radius = (sx + sz) / 4
        to_world = (mi.ScalarTransform4f().translate([x, elevation, z]).rotate([1, 0, 0], -90)
                    .scale([radius, radius, sy]))
        return {"type": "cylinder", "to_world": to_world, **material}
    radius = sy / 2  # placement made the extents of a sphere equal
    return {"type": "sphere", "center": [x, elevation + radius, z], "radius": radius, **material}


def _lighting(mi, lighting: dict) -> dict:
    items = {}
    sky = lighting.get("sky")
    if sky is not None and sky["type"] == "sunsky":
        # Mitsuba's sky model is z-up; rotate it to our y-up world (sun_direction stays in world space)
        items["sky"] = {"type": "sunsky", "turbidity": float(sky["turbidity"]), "sun_scale": float(sky["scale"]),
                        "sky_scale": float(sky["scale"]), "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90)}
        if "sun_direction" in sky:
            items["sky"]["sun_direction"] = list(map(float, sky["sun_direction"]))
    elif sky is not None:
        items["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": list(map(float, sky["radiance"]))}}
    for k, light in enumerate(lighting["point_lights"]):
        items[f"light{k}"] = {"type": "point", "position": list(map(float, light["position"])),
                              "intensity": {"type": "rgb", "value": list(map(float, light["intensity"]))}}
    return items


def scene_dict(mi, scene: Scene, max_depth: int) -> dict:
    """The procedural scene as a Mitsuba dict (integrator included)."""
    geometry = scene.spec["geometry"]
    depth = scene.spec.get("render", {}).get("max_depth", max_depth)
    items: dict = {"type": "scene", "integrator": {"type": "path", "max_depth": int(depth)}}
    if "ground" in geometry:
        (x0, z0), (x1, z1) = geometry["ground"]["min"], geometry["ground"]["max"]
        items["ground"] = _quad(mi, [(x0 + x1) / 2, 0.0, (z0 + z1) / 2], [x1 - x0, z1 - z0], True,
                                geometry["ground"]["color"])
    if "enclosure" in geometry:
        items.update(_enclosure(mi, geometry["enclosure"]))
    for k, obj in enumerate(scene.objects):
        items[f"object{k:04d}"] = _primitive(mi, obj.shape, obj.center, obj.elevation, obj.size,
                                             _material(obj.color, obj.emission))
    items.update(_lighting(mi, scene.spec["lighting"]))
    return items


def load_mitsuba_scene(mi, scene: Scene, max_depth: int):
    """A loaded Mitsuba scene; XML errors name the file.

    optimize=False: Mitsuba's mesh merging groups meshes by BSDF/emitter pointers in an unordered map, so
    the order of area emitters followed heap addresses and changed between processes; emitter sampling
    then drew other lights from the same random numbers (corridor's maps differed by up to 0.1 HDR)."""
    xml = scene.spec["geometry"].get("mitsuba_xml")
    if xml is None:
        return mi.load_dict(scene_dict(mi, scene, max_depth), optimize=False)
    try:
        return mi.load_file(xml, optimize=False)  # an exported scene brings its own integrator
    except Exception as err:  # Mitsuba reports XML errors as RuntimeError with a parser trace
        raise ConfigError(f"{scene.path}: geometry.mitsuba_xml: cannot load {xml}: {err}") from err
