"""SIGKILL during capture and during training: finished work is kept, nothing partial is taken as valid."""
import json
import signal
import subprocess
import sys
import time

import numpy as np
from conftest import base_scene_spec

from probeinterp.capture.render import capture
from probeinterp.core.panorama import read_exr


def _spawn(code: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_for(condition, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def test_sigkill_during_training_resumes_from_the_checkpoint(dataset, tmp_path):
    model = tmp_path / "cnn1.pt"
    checkpoint = tmp_path / "cnn1.checkpoint.pt"
    call = (f"from probeinterp.learning.training import train; train('cnn1', {str(dataset)!r}, {str(model)!r}, width=8, fc_out=64, "
            f"batch_size=5, epochs=400, lr=1e-3, threads=1, checkpoint_every=3, progress=False, "
            f"history_path={str(tmp_path / 'h.csv')!r})")
    victim = _spawn(call)
    assert _wait_for(checkpoint.exists), victim.stderr.read().decode()
    time.sleep(0.3)
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    assert not model.exists()
    import torch

    saved_epoch = torch.load(checkpoint, weights_only=False)["epoch"]
    assert 0 < saved_epoch < 400
    finish = call.replace("epochs=400", f"epochs={saved_epoch + 3}")
    result = subprocess.run([sys.executable, "-c", finish], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    history = np.loadtxt(tmp_path / "h.csv", delimiter=",", skiprows=1)
    assert len(history) == saved_epoch + 3 and not checkpoint.exists() and model.exists()


def test_sigkill_during_capture_keeps_finished_panoramas(make_scene, tmp_path):
    spec = base_scene_spec()
    make_scene(spec)  # writes <tmp>/scenes/testscene.yaml
    out = tmp_path / "grid"
    config = {"scenes": ["testscene"], "scenes_dir": str(tmp_path / "scenes"), "grid_subsample": 1}
    call = (f"from probeinterp.scene.config import validate_config, load_scene; from probeinterp.capture.render import capture; "
            f"cfg = validate_config({json.dumps(config)}); "
            f"capture(load_scene('testscene', cfg), 'grid', {str(out)!r}, height=32, spp=64, max_depth=3)")
    victim = _spawn(call)
    assert _wait_for(lambda: len(list(out.glob("G*.exr"))) >= 3), victim.stderr.read().decode()
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    finished = sorted(out.glob("G*.exr"))
    assert 3 <= len(finished) < 100
    for path in finished:  # every file under a final name is complete (written, then renamed)
        read_exr(path)
    scene = make_scene(spec)
    stats = capture(scene, "grid", out, height=32, spp=64, max_depth=3)
    assert stats["kept"] >= len(finished) and stats["kept"] + stats["rendered"] == 100
    assert len(list(out.glob("G*.exr"))) == 100
