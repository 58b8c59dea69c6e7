"""Terrain compressor variants and inference path: the 1x1 stem, BatchNorm folding, FastCompressor (every torch
device there is), and checkpoints from before the stem option."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from torch import nn

from quadwarp.perception.compressor import TerrainCompressor, load_compressor
from quadwarp.perception.inference import FastCompressor, fold_batchnorm, resolve_precision

SHIPPED = Path(__file__).resolve().parents[1] / "checkpoints" / "compressor" / "compressor_w32.pt"
TORCH_DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


def grids(b: int = 4, seed: int = 0) -> torch.Tensor:
    """Random occupancy (b, 100, 20, 10) uint8."""
    return (torch.rand(b, 100, 20, 10, generator=torch.Generator().manual_seed(seed)) < 0.05).to(torch.uint8)


def trained_like(stem: str = "1x1", width: int = 8) -> TerrainCompressor:
    """An untrained net with non-trivial BatchNorm statistics and affine terms and a random head, in eval mode."""
    torch.manual_seed(0)
    net = TerrainCompressor(width=width, stem=stem)
    nn.init.normal_(net.head.weight, std=0.5)
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    return net.eval()


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="stem"):
        TerrainCompressor(stem="3x3")
    with pytest.raises(ValueError, match="width"):
        TerrainCompressor(width=0)
    with pytest.raises(ValueError, match="precision"):
        resolve_precision("fp16", torch.device("cpu"))
    assert resolve_precision("auto", torch.device("cpu")) == "fp32"
    assert resolve_precision("auto", torch.device("cuda")) == "bf16"


@pytest.mark.parametrize("stem", ["none", "1x1"])
def test_fold_batchnorm_equals_eval_model(stem):
    net = trained_like(stem)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    fused = fold_batchnorm(net)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in fused.modules())
    assert sum(isinstance(m, nn.BatchNorm2d) for m in net.modules()) == 10 + (stem == "1x1")
    assert all(torch.equal(v, net.state_dict()[k]) for k, v in before.items())  # the original is untouched
    plain = copy.deepcopy(net)
    for m in plain.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.reset_parameters()  # statistics and affine terms back to identity
    occ = grids(8)
    with torch.no_grad():
        want, got = net(occ), fused(occ)
        assert float((plain(occ) - want).abs().max()) > 0.05  # the BatchNorms matter to the output
    torch.testing.assert_close(got, want, rtol=0, atol=1e-5)


@pytest.mark.parametrize("device", TORCH_DEVICES)
def test_fast_compressor_matches_model(device):
    net = trained_like("1x1").to(device)
    occ = grids(6).to(device)
    with torch.no_grad():
        want = net(occ)
    fast = FastCompressor(net, device, precision="fp32")
    opts = fast.optimizations()
    assert opts["fold_batchnorm"] and opts["channels_last"] and opts["precision"] == "fp32"
    got = fast(occ)
    assert got.dtype == torch.float32 and got.is_contiguous() and got.shape == (6, 3, 20, 10)
    atol = 1e-5 if device == "cpu" else 2e-2  # CUDA "fp32" convs use TF32
    torch.testing.assert_close(got, want, rtol=0, atol=atol)
    bf16 = FastCompressor(net, device, precision="bf16")
    assert next(bf16.model.parameters()).dtype == torch.bfloat16
    torch.testing.assert_close(bf16(occ), want, rtol=0, atol=0.1)
    captured = fast.capture(occ.clone(), log=lambda s: None)
    assert captured == (device == "cuda") and fast.optimizations()["cuda_graph"] == captured
    torch.testing.assert_close(fast(occ), got, rtol=0, atol=1e-6)  # replay (CUDA) or eager (CPU)
    torch.testing.assert_close(fast(occ[:3]), got[:3], rtol=0, atol=1e-6)  # another batch: eager


@pytest.mark.parametrize("device", TORCH_DEVICES)
@pytest.mark.parametrize("stem", ["none", "1x1"])
def test_padded_input_channels_change_nothing(device, stem):
    net = trained_like(stem).to(device)
    occ = grids(5).to(device)
    plain = FastCompressor(net, device, precision="fp32")
    padded = FastCompressor(net, device, precision="fp32", pad_channels=8)
    assert (padded.in_channels, padded.padded_channels) == (100, 104)
    assert padded.optimizations()["input_channels"] == 104 and plain.optimizations()["input_channels"] == 100
    first = next(m for m in padded.model.modules() if isinstance(m, nn.Conv2d))
    assert first.in_channels == 104 and not first.weight[:, 100:].any()
    torch.testing.assert_close(padded(occ), plain(occ), rtol=0, atol=1e-5 if device == "cpu" else 2e-2)
    torch.testing.assert_close(padded(occ[:2]), plain(occ[:2]), rtol=0, atol=1e-5 if device == "cpu" else 2e-2)
    with pytest.raises(ValueError, match="pad_channels"):
        FastCompressor(net, device, pad_channels=-1)


def test_checkpoint_without_stem_loads(tmp_path):
    torch.manual_seed(0)
    old = TerrainCompressor(width=8)
    path = tmp_path / "old.pt"
    torch.save({"model": old.state_dict(), "model_cfg": {"bins": 100, "layers": 3, "width": 8}, "epoch": 1,
                "test_mae": 0.1}, path)
    net = load_compressor(path)
    assert net.stem is None and net.config["stem"] == "none" and not net.training
    occ = grids()
    with torch.no_grad():
        torch.testing.assert_close(net(occ), old.eval()(occ), rtol=0, atol=0)


@pytest.mark.skipif(not SHIPPED.is_file(), reason="shipped checkpoint not present")
def test_shipped_checkpoint_loads_and_folds():
    net = load_compressor(SHIPPED)
    assert net.config["width"] == 32 and net.config["stem"] == "1x1" and net.stem is not None
    assert 4.5e5 < sum(p.numel() for p in net.parameters()) < 5.0e5
    occ = grids(2)
    with torch.no_grad():
        want = net(occ)
    assert 0.3 < float(want.mean()) < 2.0  # heights above z_ref, ground about 1 m
    # the path the GPU timing uses: BatchNorm folded, channels_last, the 100 bins zero-padded to 104
    for pad in (0, 8):
        torch.testing.assert_close(FastCompressor(net, "cpu", "fp32", pad_channels=pad)(occ), want, rtol=0,
                                   atol=1e-4)


def test_bench_compressor_rows(capsys):
    import json

    from quadwarp.benchmarks.compressor import conv_macs
    from quadwarp.cli import main

    one = nn.Sequential(nn.Conv2d(100, 32, 3, padding=1))
    assert conv_macs(one, (100, 20, 10)) == 200 * 32 * 100 * 9
    stem, plain = (conv_macs(TerrainCompressor(width=32, stem=s), (100, 20, 10)) for s in ("1x1", "none"))
    assert plain - stem == 200 * 32 * (9 * 100 - 100 - 9 * 32)  # first 3x3 from the bins vs 1x1 stem + 3x3
    assert main(["bench", "compressor", "--widths", "8", "--stems", "none", "1x1", "--precision", "fp32", "bf16",
                 "--batch", "4", "--device", "cpu"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [(r["stem"], r["precision"]) for r in rows] == [("none", "fp32"), ("none", "bf16"), ("1x1", "fp32"),
                                                          ("1x1", "bf16")]
    assert all(r["eager_ms"] > 0 and r["gflop"] > 0 and "graph_ms" not in r for r in rows)  # CPU: no graph
    assert main(["bench", "compressor", "--widths", "8", "--precision", "fp32", "--batch", "4", "--device", "cpu",
                 "--pad-channels", "0", "8", "--profile", "3"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [r["optimizations"]["input_channels"] for r in rows] == [100, 104]
    assert all(len(r["top_kernels"]) == 3 and r["top_kernels"][0]["ms"] >= r["top_kernels"][1]["ms"] for r in rows)
