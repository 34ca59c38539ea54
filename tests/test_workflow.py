"""The Snakemake DAG on config/mini.yaml, in a scratch copy of the repository."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

SNAKEMAKE = [sys.executable, "-m", "snakemake"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    work = tmp_path_factory.mktemp("pipeline")
    for item in ("Snakefile", "workflow", "config", "scenes", "environment.yml"):
        copy = shutil.copytree if (REPO / item).is_dir() else shutil.copy
        copy(REPO / item, work / item)
    return work


def run(workdir: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*SNAKEMAKE, *args], cwd=workdir, capture_output=True, text=True, timeout=1500)


def test_lint_is_clean(workdir):
    result = run(workdir, "--lint")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Congratulations" in result.stdout + result.stderr


def test_bad_config_fails_before_any_job(workdir):
    (workdir / "bad.yaml").write_text("render: {spp: many}\n")
    result = run(workdir, "-c1", "all", "--configfile", "bad.yaml")
    assert result.returncode != 0
    assert "render.spp: 'many' is not of type 'integer'" in result.stderr
    assert not (workdir / "results").exists()


@pytest.mark.smoke
def test_mini_dag_builds(workdir):
    result = run(workdir, "-c2", "all", "--configfile", "config/mini.yaml")
    assert result.returncode == 0, result.stderr[-4000:]
    results = workdir / "results"
    for figure in ("triangulation.png", "scenes.png"):
        assert (results / "figures" / figure).stat().st_size > 10_000
    for scene in ("building", "corridor"):
        assert len(list((results / scene / "probes").glob("*.exr"))) == 25
        assert sorted(p.stem for p in (results / scene / "points").glob("*.exr")) == ["A", "B", "C", "D"]
        assert (results / scene / "triangulation.json").is_file()
        assert (results / "logs" / "capture" / scene / "grid-00.log").is_file()
    # nothing left to do: a second run is a no-op
    again = run(workdir, "-c2", "all", "--configfile", "config/mini.yaml", "--dry-run")
    assert "Nothing to be done" in again.stdout + again.stderr
