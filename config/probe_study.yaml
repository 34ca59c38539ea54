# The probe-resolution study, on top of the default config:
#   snakemake -c2 all --configfile config/config.yaml config/probe_study.yaml
# Reproject and IDW on the default capture's probes and on probes captured at twice the map size (the same spp a
# pixel; the capture renders 4 x the pixels), scored at the held-out points beside the noise floor and timed in one
# job: results/tables/probe_study.csv (README, "Configs"; docs/methods.md, "Probes finer than the map").
probe_study:
  scenes: [building, room, courtyard]
  scales: [2]
