"""core.provenance: which code a workflow script's jobs depend on, and its digest (the rules' `code` param)."""
import glob
from pathlib import Path

import pytest

from probeinterp.core.provenance import PACKAGE_DIR, code_digest, source_files

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def package(tmp_path):
    """A package `pkg` of three layers, imported absolutely, relatively, inside a function and as
    `from . import module`, with a data folder; one module nobody imports."""
    files = {
        "pkg/__init__.py": '"""The package."""\n',
        "pkg/low/__init__.py": "",
        "pkg/low/maths.py": "def twice(x):\n    return 2 * x\n",
        "pkg/low/tables/values.csv": "a,b\n1,2\n",
        "pkg/mid/__init__.py": "from . import blend\n",
        "pkg/mid/blend.py": "from ..low.maths import twice\n\ndef mix(a):\n    return twice(a)\n",
        "pkg/mid/lazy.py": "def later():\n    from pkg.low import maths\n    return maths\n",
        "pkg/unused.py": "VALUE = 1\n",
        "script.py": "import numpy\nfrom pkg.mid import lazy\nfrom pkg.mid.blend import mix\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


def names(package: Path) -> list[str]:
    return [p.relative_to(package).as_posix() for p in source_files(package / "script.py", package / "pkg")]


def test_the_closure_follows_every_kind_of_import_and_the_packages_around_them(package):
    assert names(package) == ["script.py", "pkg/__init__.py", "pkg/low/__init__.py", "pkg/low/maths.py",
                              "pkg/mid/__init__.py", "pkg/mid/blend.py", "pkg/mid/lazy.py",
                              "pkg/low/tables/values.csv"]


def test_a_code_edit_changes_the_digest_and_a_docstring_comment_or_layout_edit_does_not(package):
    before = code_digest(package / "script.py", package / "pkg")
    maths = package / "pkg/low/maths.py"
    maths.write_text('"""Arithmetic."""\n# why: doubling\n\n\ndef twice(x):\n'
                     '    """Twice x."""\n    return 2*x  # two\n')
    assert code_digest(package / "script.py", package / "pkg") == before
    maths.write_text("def twice(x):\n    return 3 * x\n")
    assert code_digest(package / "script.py", package / "pkg") != before


def test_a_data_edit_and_an_unimported_module_edit(package):
    before = code_digest(package / "script.py", package / "pkg")
    (package / "pkg/unused.py").write_text("VALUE = 2\n")
    assert code_digest(package / "script.py", package / "pkg") == before
    (package / "pkg/low/tables/values.csv").write_text("a,b\n1,3\n")
    assert code_digest(package / "script.py", package / "pkg") != before


def test_bad_script_paths_and_syntax_are_named(package):
    with pytest.raises(FileNotFoundError, match="nowhere.py"):
        code_digest(package / "nowhere.py", package / "pkg")
    (package / "pkg/mid/blend.py").write_text("def mix(a:\n")
    with pytest.raises(SyntaxError, match="blend.py"):
        code_digest(package / "script.py", package / "pkg")


def test_every_workflow_script_reaches_the_modules_it_runs():
    """The real scripts: the reprojection's timing job depends on the reprojection, and the config schema
    (package data) is in the closure of any script that validates a config."""
    speed = [path.relative_to(PACKAGE_DIR.parent).as_posix()
             for path in source_files(REPO / "workflow/scripts/speed_scene.py")[1:]]
    assert "probeinterp/methods/reproject.py" in speed and "probeinterp/scene/schemas/config.schema.yaml" in speed
    digests = {Path(s).name: code_digest(s) for s in glob.glob(str(REPO / "workflow/scripts/*.py"))}
    assert len(set(digests.values())) == len(digests)  # every script's code is its own
