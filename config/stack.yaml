# Adds the stack-of-planes comparison to another config: the volume scene courtyard also trained as one planar
# CNN1 per level of its training grid (results/tables/stack.csv). With the default config, 4 more CNN1
# trainings of a quarter of the samples each (about as long as the volume's CNN1):
#   snakemake -c2 all --configfile config/config.yaml config/stack.yaml
stack_of_planes: {scenes: [courtyard]}
