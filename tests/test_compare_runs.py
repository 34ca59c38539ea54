"""scripts/compare_runs.py, the checks of make test-slurm, on small made-up runs."""
import importlib.util

import pytest
from conftest import REPO

spec = importlib.util.spec_from_file_location("compare_runs", REPO / "scripts" / "compare_runs.py")
compare_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_runs)

MSE = "scene,method,mse\nroom,cnn1,12.5\nroom,idw,9.25\n"
TIMING = "scene,method,total_ms,repeats,device\nroom,cnn1,{ms},{n},cpu: x\n"


def results(root, mse=MSE, ms="1.5", n="20", device="cpu: x"):
    tables = root / "results" / "tables"
    tables.mkdir(parents=True)
    (tables / "mse.csv").write_text(mse)
    (tables / "timing.csv").write_text(TIMING.format(ms=ms, n=n).replace("cpu: x", device))
    return root / "results"


def test_timed_columns_may_differ_and_the_rest_must_not(tmp_path):
    local = results(tmp_path / "a")
    slurm = results(tmp_path / "b", ms="2.75", n="11")
    matched, problems = compare_runs.compare_tables(local, slurm)
    assert problems == [] and matched == {"mse.csv": [], "timing.csv": ["total_ms", "repeats"]}

    other = results(tmp_path / "c", mse=MSE.replace("9.25", "9.250001"), device="cuda: y")
    _, problems = compare_runs.compare_tables(local, other)
    assert len(problems) == 2
    assert "mse.csv: 1 cell(s) differ, first line 3 column mse: '9.25' locally, '9.250001' on SLURM" in problems
    assert any(p.startswith("timing.csv: 1 cell(s) differ") and "column device" in p for p in problems)


def test_a_missing_table_or_row_is_a_difference(tmp_path):
    local = results(tmp_path / "a")
    slurm = results(tmp_path / "b", mse=MSE.rsplit("room,idw", 1)[0])
    (local / "tables" / "loss.csv").write_text("scene,loss\nroom,1\n")
    _, problems = compare_runs.compare_tables(local, slurm)
    assert "mse.csv: 2 rows locally, 1 on SLURM" in problems
    assert any(p.startswith("loss.csv: missing") for p in problems)


@pytest.mark.parametrize("name", ["total_ms", "full_total_vs_idw", "total_vs_cnn1", "wall_s", "samples_per_s", "fps",
                                  "pareto", "full_speedup_vs_fp32", "repeats", "full_total_vs_reproject"])
def test_timed_names(name):
    assert compare_runs.TIMED.search(name)


@pytest.mark.parametrize("name", ["mse", "heldout_mse", "mse_change_pct", "last_loss", "frames", "threads",
                                  "ground_truth_noise", "samples", "points_better", "mse_ratio_to_idw"])
def test_measured_names_are_compared(name):
    assert not compare_runs.TIMED.search(name)


LOG = """
Job 3 has been submitted with SLURM jobid 11 (log: /w/.snakemake/slurm_logs/rule_capture/room_probes/11.log).
Job 5 has been submitted with SLURM jobid 12 (log: /w/.snakemake/slurm_logs/rule_train/room_cnn1/12.log).
Finished jobid: 3 (Rule: capture)
Finished jobid: 5 (Rule: train)
Finished jobid: 0 (Rule: all)
"""


def jobcomp(*records):
    """(jobcomp/filetxt lines, epilog GPU lines) of (id, state, partition, GPUs, exit code) records."""
    return ("\n".join(f"JobId={i} Name=x JobState={state} Partition={part} Tres=cpu=1,mem=8M,node=1 ExitCode={code}"
                      for i, state, part, _, code in records),
            "\n".join(f"JobId={i} GPUs={gpus}" for i, _, _, gpus, _ in records))


def test_every_job_ran_on_slurm_in_its_partition():
    done = jobcomp(("11", "COMPLETED", "cpu", "none", "0:0"), ("12", "COMPLETED", "gpu", "0", "0:0"))
    per_rule, problems = compare_runs.check_jobs(LOG, *done, {"train"})
    assert problems == [] and per_rule == {"capture": 1, "train": 1}


def test_a_local_failed_or_misplaced_job_is_reported():
    local_job = LOG + "Finished jobid: 7 (Rule: tradeoff)\n"
    done = jobcomp(("11", "FAILED", "cpu", "none", "1:0"), ("12", "COMPLETED", "gpu", "none", "0:0"))
    _, problems = compare_runs.check_jobs(local_job, *done, {"train"})
    assert "job 3 (rule capture): SLURM job 11 ended FAILED with exit code 1:0" in problems
    assert ("job 5 (rule train): SLURM job 12 ran in partition gpu without a GPU; expected gpu with one"
            in problems)
    assert "job 7 (rule tradeoff) finished without a SLURM submission" in problems


def test_gpu_rules_of_the_profile():
    assert compare_runs.gpu_rules(REPO / "profiles" / "slurm" / "config.yaml") == {
        "train", "train_variant", "train_plane", "prune", "speed_scene", "evaluate_variant", "train_study"}


def test_the_profile_gives_every_rule_cluster_resources():
    """A rule added without memory and run time in the SLURM profile would run with the cluster's defaults."""
    import re

    import yaml

    rules = {name for smk in (REPO / "workflow" / "rules").glob("*.smk")
             for name in re.findall(r"^rule (\w+):", smk.read_text(), flags=re.M)}
    profile = yaml.safe_load((REPO / "profiles" / "slurm" / "config.yaml").read_text())["set-resources"]
    assert rules == set(profile)
    assert all({"mem_mb", "runtime"} <= set(resources) for resources in profile.values())
