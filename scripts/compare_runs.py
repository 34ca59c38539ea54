"""Checks of make test-slurm: a SLURM run of the workflow against a local run of the same config.

1. Tables: every results/tables/*.csv of both runs, cell for cell (the CSV text), except the columns that
   are wall-clock time or decided by it (TIMED). Training and capture are deterministic on a CPU with the
   config's seeds, so everything else (accuracy, losses, coverage, smoothness, settings) must be equal.
2. Jobs: every job of the SLURM run's Snakemake log was submitted to SLURM and finished there COMPLETED
   with exit code 0 (the cluster's job completion log, jobcomp/filetxt), rules that ask for a GPU in the
   profile in the gpu partition with a GPU allocated (the cluster's epilog log of SLURM_JOB_GPUS), the
   others in the cpu partition without one.

Usage: compare_runs.py --local DIR --slurm DIR --snakemake-log FILE --jobcomp FILE --gpus FILE --profile FILE
Tables only (two runs of any kind, e.g. before and after a refactor): compare_runs.py --local DIR --slurm DIR
"""
from __future__ import annotations

import argparse
import csv
import re
import sys
from collections import Counter, defaultdict
from pathlib import Path

import yaml

# Wall-clock time, and what is computed from it: times (*_ms, wall_s, samples_per_s), frame rates, time
# ratios (*_vs_idw, *_vs_cnn1, *_vs_fp32, *_vs_reproject), timing repeats (a timing stops after
# speed.max_timing_s) and the speed-accuracy Pareto flag (its front is on total time).
TIMED = re.compile(r"(_ms|_s|_vs_idw|_vs_cnn1|_vs_fp32|_vs_reproject)$|^(fps|repeats|pareto)$")
# Rules that are no job: Snakemake's target rule has no action, so nothing is submitted for it.
NO_JOB_RULES = {"all"}

SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\d+) \(log: .*/rule_([A-Za-z0-9_]+)/")
FINISHED = re.compile(r"Finished jobid: (\d+) \(Rule: ([A-Za-z0-9_]+)\)")


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as stream:
        rows = list(csv.reader(stream))
    if not rows:
        raise ValueError(f"{path}: empty table")
    return rows[0], rows[1:]


def compare_tables(local: Path, slurm: Path) -> tuple[dict[str, list[str]], list[str]]:
    """({table: excluded timed columns} for the tables that matched, [differences]) of two results/ folders."""
    tables = sorted({p.name for p in (local / "tables").glob("*.csv")} | {p.name for p in (slurm / "tables").glob("*.csv")})
    if not tables:
        return {}, [f"{local / 'tables'}: no tables"]
    matched, problems = {}, []
    for name in tables:
        paths = [local / "tables" / name, slurm / "tables" / name]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            problems.append(f"{name}: missing {', '.join(missing)}")
            continue
        (head_a, rows_a), (head_b, rows_b) = read_csv(paths[0]), read_csv(paths[1])
        if head_a != head_b:
            problems.append(f"{name}: columns differ: {head_a} vs {head_b}")
            continue
        if len(rows_a) != len(rows_b):
            problems.append(f"{name}: {len(rows_a)} rows locally, {len(rows_b)} on SLURM")
            continue
        timed = [c for c in head_a if TIMED.search(c)]
        compared = [i for i, c in enumerate(head_a) if c not in timed]
        differing = [(n, head_a[i], a[i], b[i]) for n, (a, b) in enumerate(zip(rows_a, rows_b), start=2)
                     for i in compared if a[i] != b[i]]
        if differing:
            line, column, a, b = differing[0]
            problems.append(f"{name}: {len(differing)} cell(s) differ, first line {line} column {column}: "
                            f"{a!r} locally, {b!r} on SLURM")
        else:
            matched[name] = timed
    return matched, problems


def parse_snakemake_log(text: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """({snakemake job id: rule} of finished jobs, {snakemake job id: [SLURM job ids, in submission order]})."""
    finished = {job: rule for job, rule in FINISHED.findall(text)}
    submitted = defaultdict(list)
    for job, slurm_id, _rule in SUBMITTED.findall(text):
        submitted[job].append(slurm_id)
    return finished, dict(submitted)


def parse_records(text: str) -> dict[str, dict[str, str]]:
    """{SLURM job id: fields} of a log of one `JobId=... Key=value ...` line per job (jobcomp/filetxt)."""
    jobs = {}
    for line in text.splitlines():
        fields = dict(item.split("=", 1) for item in line.split() if "=" in item)
        if "JobId" in fields:
            jobs[fields["JobId"]] = fields
    return jobs


def gpu_rules(profile: Path) -> set[str]:
    """The rules the profile's set-resources give a GPU."""
    resources = yaml.safe_load(profile.read_text()).get("set-resources") or {}
    return {rule for rule, values in resources.items() if int(values.get("gpu", 0) or 0) > 0}


def check_jobs(log_text: str, jobcomp_text: str, gpus_text: str, gpu: set[str]) -> tuple[Counter, list[str]]:
    """(SLURM jobs per rule, [problems]): every finished job ran as a SLURM job, COMPLETED, where it should.
    `gpus_text`: lines `JobId=<id> GPUs=<SLURM_JOB_GPUS or none>`."""
    finished, submitted = parse_snakemake_log(log_text)
    done, gpus = parse_records(jobcomp_text), parse_records(gpus_text)
    per_rule, problems = Counter(), []
    if not finished:
        problems.append("the Snakemake log names no finished job")
    for job, rule in sorted(finished.items(), key=lambda item: int(item[0])):
        if rule in NO_JOB_RULES:
            continue
        ids = submitted.get(job)
        if not ids:
            problems.append(f"job {job} (rule {rule}) finished without a SLURM submission")
            continue
        for slurm_id in ids:
            record = done.get(slurm_id)
            if record is None:
                problems.append(f"job {job} (rule {rule}): SLURM job {slurm_id} is not in the job completion log")
                continue
            if record.get("JobState") != "COMPLETED" or record.get("ExitCode") != "0:0":
                problems.append(f"job {job} (rule {rule}): SLURM job {slurm_id} ended {record.get('JobState')} "
                                f"with exit code {record.get('ExitCode')}")
            has_gpu = gpus.get(slurm_id, {}).get("GPUs", "none") != "none"
            partition = record.get("Partition")
            want = ("gpu", True) if rule in gpu else ("cpu", False)
            if (partition, has_gpu) != want:
                problems.append(f"job {job} (rule {rule}): SLURM job {slurm_id} ran in partition {partition} "
                                f"{'with' if has_gpu else 'without'} a GPU; expected {want[0]} "
                                f"{'with' if want[1] else 'without'} one")
        per_rule[rule] += len(ids)
    return per_rule, problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--local", type=Path, required=True, help="workdir of the local run")
    parser.add_argument("--slurm", type=Path, required=True, help="workdir of the SLURM run")
    jobs = parser.add_argument_group("the SLURM run's jobs (all four, or none: tables only)")
    jobs.add_argument("--snakemake-log", type=Path, help="output of the SLURM run's snakemake")
    jobs.add_argument("--jobcomp", type=Path, help="the cluster's jobcomp/filetxt log")
    jobs.add_argument("--gpus", type=Path, help="the cluster's log of each job's GPUs")
    jobs.add_argument("--profile", type=Path, help="the SLURM profile the run used")
    args = parser.parse_args(argv)
    job_files = [args.snakemake_log, args.jobcomp, args.gpus, args.profile]
    if any(job_files) and not all(job_files):
        parser.error("--snakemake-log, --jobcomp, --gpus and --profile go together")

    matched, problems = compare_tables(args.local / "results", args.slurm / "results")
    for name, timed in matched.items():
        print(f"table {name}: equal" + (f" (timed columns not compared: {', '.join(timed)})" if timed else ""))
    if all(job_files):
        per_rule, job_problems = check_jobs(args.snakemake_log.read_text(), args.jobcomp.read_text(),
                                            args.gpus.read_text(), gpu_rules(args.profile))
        problems += job_problems
        print(f"SLURM jobs: {sum(per_rule.values())} ({', '.join(f'{r} {n}' for r, n in sorted(per_rule.items()))}; "
              f"with a GPU: {', '.join(sorted(r for r in per_rule if r in gpu_rules(args.profile)))})")
    for problem in problems:
        print(f"FAIL: {problem}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
