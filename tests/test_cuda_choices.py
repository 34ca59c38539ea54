"""The precision choices of CUDA training (train.uses_autocast), decided without a GPU: torch.cuda's device
queries are replaced, the decisions are the code's own."""
import pytest
import torch

from probeinterp.learning import training as train


@pytest.fixture
def restore_backends():
    saved = (torch.backends.cuda.matmul.fp32_precision, torch.backends.cudnn.conv.fp32_precision,
             torch.backends.cudnn.benchmark)
    yield
    (torch.backends.cuda.matmul.fp32_precision, torch.backends.cudnn.conv.fp32_precision,
     torch.backends.cudnn.benchmark) = saved


def fake_gpu(monkeypatch, capability):
    monkeypatch.setattr(torch.cuda, "get_device_capability", lambda device=None: capability)
    monkeypatch.setattr(torch.cuda, "get_device_name", lambda device=None: f"fake sm_{capability[0]}{capability[1]}")


def fake_cpu(monkeypatch, bf16_units: bool):
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: bf16_units)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False)


@pytest.mark.parametrize("mixed_precision", [True, False])
def test_cpu_training_keeps_the_config_and_the_backends(restore_backends, monkeypatch, mixed_precision):
    fake_cpu(monkeypatch, bf16_units=True)
    before = torch.backends.cuda.matmul.fp32_precision, torch.backends.cudnn.benchmark
    assert train.uses_autocast(torch.device("cpu"), mixed_precision) is mixed_precision
    assert (torch.backends.cuda.matmul.fp32_precision, torch.backends.cudnn.benchmark) == before


def test_cpus_without_bf16_units_train_and_infer_in_fp32(monkeypatch, caplog):
    """An AVX2-only CPU emulates bf16 (8x slower than fp32 for CNN1): neither training nor the optimised
    inference chooses it there, whatever the config asks."""
    from probeinterp.methods.inference import optimise_for_inference
    fake_cpu(monkeypatch, bf16_units=False)
    with caplog.at_level("WARNING"):
        assert train.uses_autocast(torch.device("cpu"), True) is False
    assert "has no bf16 units: training in fp32" in caplog.text
    model = torch.nn.Sequential(torch.nn.Conv2d(3, 3, 3))
    check = ((torch.rand(1, 3, 8, 8),), lambda out: out.numpy())  # never reached: no trial without bf16 units
    assert optimise_for_inference(model, check)[1] == torch.float32


def test_ampere_and_later_train_in_bf16_with_tf32(restore_backends, monkeypatch):
    fake_gpu(monkeypatch, (9, 0))
    assert train.uses_autocast(torch.device("cuda"), True) is True
    assert train.uses_autocast(torch.device("cuda"), False) is False  # the config can still turn it off
    assert torch.backends.cuda.matmul.fp32_precision == "tf32"
    assert torch.backends.cudnn.conv.fp32_precision == "tf32"
    assert torch.backends.cudnn.benchmark


def test_gpus_without_bf16_units_train_in_fp32(restore_backends, monkeypatch, caplog):
    fake_gpu(monkeypatch, (7, 0))
    with caplog.at_level("WARNING"):
        assert train.uses_autocast(torch.device("cuda"), True) is False
    assert "fake sm_70 has no bf16 units" in caplog.text

