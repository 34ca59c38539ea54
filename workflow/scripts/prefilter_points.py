from probeinterp.core.logs import logged
from probeinterp.core.panorama import read_exr
from probeinterp.engine.prefilter import write_engine_maps

with logged(snakemake.log[0]):
    engine = snakemake.params.engine
    for source, chain, cube in zip(snakemake.input, snakemake.output.chains, snakemake.output.cubes):
        hdr, position = read_exr(source)
        write_engine_maps(hdr, position, chain, cube, engine["roughness"], engine["samples"], engine.get("cube_size"))
        print(f"{source} -> {chain}, {cube}")
