# All six scenes: the paper's five (building, room, forest, corridor, city) and the volume scene courtyard, with
# every other setting the default's, so a scene's tables are the same in both runs:
#   snakemake -c2 all --configfile config/config.yaml config/all_scenes.yaml   (make run CONFIGS=config/all_scenes.yaml)
# On 2 cores it takes about twice the default: 84 minutes on an AMD EPYC without bf16 units, 41 on a Xeon with AMX
# (README, "Default config and its trade-offs").
scenes: [building, room, forest, corridor, city, courtyard]
