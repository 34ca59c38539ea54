"""Route a job's logging, warnings and progress bars (stderr) into its Snakemake log file."""
from __future__ import annotations

import contextlib
import logging
from pathlib import Path


@contextlib.contextmanager
def logged(path: str | Path):
    """Send logging and stderr to `path` for the duration; errors are logged with their traceback."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", buffering=1) as stream, contextlib.redirect_stderr(stream):
        handler = logging.StreamHandler(stream)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root = logging.getLogger()
        root.addHandler(handler)
        root.setLevel(logging.INFO)
        try:
            yield
        except Exception:
            logging.getLogger("probeinterp").exception("job failed")
            raise
        finally:
            root.removeHandler(handler)
