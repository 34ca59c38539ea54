"""Command line: predict an environment map at a point of a trained scene, without Snakemake.

    probeinterp predict results/building --method cnn1 --at -128 6 128 --out map.exr
    probeinterp bench-train --height 64 --width 32
    probeinterp bench-infer results/*/models/cnn1.pt --height 256
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import bench
from .methods import METHODS, load_methods
from .panorama import to_ldr, write_exr
from .triangulation import Triangulation


def predict(args: argparse.Namespace) -> int:
    scene_dir = Path(args.scene_dir)
    triangulation = Triangulation.from_json(scene_dir / "triangulation.json")
    method = load_methods([args.method], scene_dir / "models", scene_dir / "probes", triangulation)[args.method]
    hdr = method.predict(args.at)
    out = Path(args.out)
    if out.suffix.lower() == ".png":
        from PIL import Image

        Image.fromarray(to_ldr(hdr, args.exposure)).save(out)
    else:
        write_exr(out, hdr, args.at)
    print(f"{args.method} at {args.at} -> {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="probeinterp", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    p = commands.add_parser("predict", help="the environment map of one method at one point")
    p.add_argument("scene_dir", help="a scene's results folder (with models/, probes/, triangulation.json)")
    p.add_argument("--method", choices=METHODS, default="cnn1")
    p.add_argument("--at", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"))
    p.add_argument("--out", required=True, help=".exr (HDR) or .png (LDR with --exposure)")
    p.add_argument("--exposure", type=float, default=0.0)
    p.set_defaults(run=predict)
    b = commands.add_parser("bench-train", help="training samples/s under each speed option", add_help=False)
    b.set_defaults(run=lambda a: bench.main(a.rest) or 0)
    b.add_argument("rest", nargs=argparse.REMAINDER)
    i = commands.add_parser("bench-infer", help="CNN inference: torch eager, optimised, ONNX Runtime", add_help=False)
    i.set_defaults(run=lambda a: bench.inference_main(a.rest) or 0)
    i.add_argument("rest", nargs=argparse.REMAINDER)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
