# SLURM profile of this workflow (Snakemake 9 workflow profile): `--workflow-profile slurm`, see README.md
# "On a cluster". Resources are sized for config/paper.yaml (512 x 256 maps, the paper's grids and epochs);
# smaller configs use a fraction of them. Site settings (account, partitions) are not here: they go on the
# command line (`--default-resources slurm_account=...`, `--slurm-partition-config ...`), and this profile
# sets no default-resources, so those are not overridden by it (a workflow profile's key replaces the
# command line's and other profiles' whole key).
executor: slurm
jobs: 100
latency-wait: 60           # shared file systems can show a job's outputs late on the submitting node
retries: 1                 # a job killed at its time limit reruns once; train resumes from its checkpoint
rerun-incomplete: true
printshellcmds: true
slurm-keep-successful-logs: true   # .snakemake/slurm_logs/rule_<name>/...: what sbatch ran, per job

# Timing jobs take a whole machine locally (threads: WHOLE_MACHINE, lowered to --cores); on a cluster no
# --cores caps them, so they ask for a fixed share of a node here.
set-threads:
  capture: 4
  pack_reprojected: 8
  speed_scene: 8
  evaluate_variant: 8
  evaluate_compression: 8
  evaluate_probe_study: 8

# Per rule: mem_mb (MB), runtime (minutes), gpu (count). GPU rules: training (CUDA where training.device
# auto finds it) and the timings, which time torch on the device training used (paper section 4.2).
set-resources:
  capture:              {mem_mb: 8000, runtime: 480}   # one grid shard: ~80 panoramas at 512 x 256
  triangulate:          {mem_mb: 4000, runtime: 30}
  pack_dataset:         {mem_mb: 16000, runtime: 60}   # the whole grid in float32 (city: 1306 maps)
  pack_reprojected:     {mem_mb: 16000, runtime: 480}  # every sample's warp, 0.1-6 s each at 512 x 256
  train:                {mem_mb: 16000, runtime: 2880, gpu: 1}   # the paper's scale trains for days a model
  train_variant:        {mem_mb: 16000, runtime: 2880, gpu: 1}
  prune:                {mem_mb: 16000, runtime: 720, gpu: 1}
  train_study:          {mem_mb: 16000, runtime: 2880, gpu: 1}
  evaluate_study:       {mem_mb: 8000, runtime: 60}
  table_study:          {mem_mb: 2000, runtime: 15}
  evaluate_probe_study: {mem_mb: 16000, runtime: 120}  # reproject's twins on 1024 x 512 probes: 5 GB at 128 x 64 maps
  table_training:       {mem_mb: 2000, runtime: 15}
  figure_loss_curves:   {mem_mb: 2000, runtime: 15}
  predict:              {mem_mb: 8000, runtime: 60}
  evaluate_scene:       {mem_mb: 8000, runtime: 60}
  evaluate_heldout:     {mem_mb: 16000, runtime: 360}  # 200 points, every method, LPIPS and FLIP
  combine_table:        {mem_mb: 2000, runtime: 15}
  paper_comparison:     {mem_mb: 2000, runtime: 15}
  figure_predictions:   {mem_mb: 4000, runtime: 30}
  figure_triangulation: {mem_mb: 2000, runtime: 15}
  figure_scenes:        {mem_mb: 2000, runtime: 15}
  speed_scene:          {mem_mb: 16000, runtime: 720, gpu: 1}    # 1000 repeats, 300-frame render loops
  evaluate_variant:     {mem_mb: 8000, runtime: 240, gpu: 1}
  tradeoff:             {mem_mb: 2000, runtime: 15}
  figure_smoothness:    {mem_mb: 2000, runtime: 15}
  export_onnx:          {mem_mb: 8000, runtime: 60}
  export_probe_meshes:  {mem_mb: 8000, runtime: 60}
  quantize_int8:        {mem_mb: 16000, runtime: 120}  # calibrated on every training position
  prefilter_points:     {mem_mb: 8000, runtime: 120}
  evaluate_compression: {mem_mb: 16000, runtime: 480}  # ONNX Runtime and torch on the CPU, against IDW
  figure_error_by_height: {mem_mb: 2000, runtime: 15}
  plane_dataset:        {mem_mb: 16000, runtime: 30}   # one level of a volume's packed grid (stack of planes)
  train_plane:          {mem_mb: 16000, runtime: 2880, gpu: 1}   # as train: one CNN1 per level
  evaluate_stack:       {mem_mb: 16000, runtime: 240}
  viewer_scene:         {mem_mb: 4000, runtime: 60}    # every method's map at 200 held-out points, as PNGs
  viewer:               {mem_mb: 2000, runtime: 15}
