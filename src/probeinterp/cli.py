"""Command line: predict an environment map at a point of a trained scene, without Snakemake.

    probeinterp predict results/building --method cnn1 --at -128 6 128 --out map.exr
    probeinterp predict results/building --at -128 6 128 --out map.exr --roughness 0 0.25 0.5 1 --cubemap
    probeinterp bench-train --height 64 --width 32
    probeinterp bench-infer results/*/models/cnn1.pt --height 256
    probeinterp bench-warp results/corridor --height 64 256
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .core.names import METHODS
from .core.panorama import to_ldr, write_exr
from .engine.prefilter import DEFAULT_SAMPLES, write_engine_maps
from .evaluation import bench
from .methods.loader import load_methods
from .scene.config import read_yaml
from .scene.triangulation import Triangulation


def scene_exposure(args: argparse.Namespace, scene_dir: Path) -> float:
    """--exposure if given, else the exposure of the scene file named like the results folder."""
    if args.exposure is not None:
        return args.exposure
    scene_file = Path(args.scenes_dir) / f"{scene_dir.resolve().name}.yaml"
    if not scene_file.is_file():
        raise SystemExit(f"probeinterp predict: no scene file {scene_file} to take the exposure from; "
                         "pass --exposure or --scenes-dir")
    return float(read_yaml(scene_file).get("exposure", 0.0))


def predict(args: argparse.Namespace) -> int:
    scene_dir = Path(args.scene_dir)
    triangulation = Triangulation.from_json(scene_dir / "triangulation.json")
    method = load_methods([args.method], scene_dir / "models", scene_dir / "probes", triangulation)[args.method]
    hdr = method.predict(args.at)
    out = Path(args.out)
    if out.suffix.lower() == ".png":
        from PIL import Image

        Image.fromarray(to_ldr(hdr, scene_exposure(args, scene_dir))).save(out)
    else:
        write_exr(out, hdr, args.at)
    written = [out]
    if args.roughness or args.cubemap:
        # the cube alone (no --roughness) is the mirror map's: one level of roughness 0
        ggx = out.with_suffix(".ggx.exr") if args.roughness else None
        cube = out.with_suffix(".cube.exr") if args.cubemap else None
        write_engine_maps(hdr, args.at, ggx, cube, args.roughness or [0.0], args.samples, args.cube_size)
        written += [path for path in (ggx, cube) if path is not None]
    print(f"{args.method} at {args.at} -> {', '.join(map(str, written))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="probeinterp", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    p = commands.add_parser("predict", help="the environment map of one method at one point")
    p.add_argument("scene_dir", help="a scene's results folder (with models/, probes/, triangulation.json)")
    p.add_argument("--method", choices=METHODS, default=METHODS[0])
    p.add_argument("--at", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"))
    p.add_argument("--out", required=True, help=".exr (HDR) or .png (LDR with --exposure)")
    p.add_argument("--exposure", type=float, default=None, help="stops for the PNG (default: the scene file's)")
    p.add_argument("--scenes-dir", default="scenes", help="where the scene files are (for the default exposure)")
    p.add_argument("--roughness", nargs="+", type=float, metavar="R",
                   help="also write <out>.ggx.exr: the GGX-prefiltered mip chain, one part per roughness "
                        "(perceptual, alpha = R^2), level k at height h / 2^k")
    p.add_argument("--cubemap", action="store_true",
                   help="also write <out>.cube.exr: the map (or each --roughness level) as six cube faces, "
                        "OpenGL / Unity order +X -X +Y -Y +Z -Z stacked top to bottom")
    p.add_argument("--cube-size", type=int, default=None, help="cube face size of level 0 (default: width / 4)")
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, help="GGX samples per texel")
    p.set_defaults(run=predict)
    b = commands.add_parser("bench-train", help="training samples/s under each speed option", add_help=False)
    b.set_defaults(run=lambda a: bench.main(a.rest) or 0)
    b.add_argument("rest", nargs=argparse.REMAINDER)
    i = commands.add_parser("bench-infer", help="CNN inference: torch eager, optimised, ONNX Runtime", add_help=False)
    i.set_defaults(run=lambda a: bench.inference_main(a.rest) or 0)
    i.add_argument("rest", nargs=argparse.REMAINDER)
    w = commands.add_parser("bench-warp", help="reproject against IDW and CNN1 on a scene's probes", add_help=False)
    w.set_defaults(run=lambda a: bench.warp_main(a.rest) or 0)
    w.add_argument("rest", nargs=argparse.REMAINDER)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
