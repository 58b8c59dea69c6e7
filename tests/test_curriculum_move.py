"""The curriculum's row rule (``curriculum_move``, legged_gym's ``terrain_levels_vel``): torch on every device
against a plain-Python reference and hand-worked cases."""

import numpy as np
import pytest
import torch

from quadwarp.terrain.curriculum import curriculum_move

DEVICES = ["cpu"] + (["cuda:0"] if torch.cuda.is_available() else [])


def reference(dist, commanded, tile):
    """Row by row in plain Python: up past half a tile, else down short of half the commanded distance."""
    return [1 if d > 0.5 * tile else (-1 if d < 0.5 * c else 0) for d, c in zip(dist, commanded)]


def test_hand_worked_cases():
    dist = torch.tensor([4.1, 4.0, 3.0, 1.0, 1.0, 0.0])
    commanded = torch.tensor([20.0, 0.0, 5.0, 2.0, 2.1, 0.0])
    # past 4 m up whatever was commanded; 4.0 m is not past; 3 of 5 stays; 1 of 2 stays (not short); 1 of 2.1 down
    assert curriculum_move(dist, commanded, 8.0).tolist() == [1, 0, 0, 0, -1, 0]


@pytest.mark.parametrize("device", DEVICES)
def test_torch_matches_the_reference(device):
    rng = np.random.default_rng(0)
    dist, commanded = rng.uniform(0, 8, 256), rng.uniform(0, 16, 256)
    want = reference(dist, commanded, 8.0)
    got = curriculum_move(torch.tensor(dist, device=device), torch.tensor(commanded, device=device), 8.0)
    assert got.dtype == torch.long and got.device.type == torch.device(device).type and got.cpu().tolist() == want
    assert {-1, 0, 1} == set(want)


@pytest.mark.parametrize("device", DEVICES)
def test_commanded_step_turns_the_command_into_the_world_frame(device):
    from quadwarp.terrain.curriculum import commanded_step

    rng = np.random.default_rng(1)
    v, yaw = rng.uniform(-1, 1, (64, 2)), rng.uniform(-np.pi, np.pi, 64)
    c, s = np.cos(yaw), np.sin(yaw)
    want = np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1) * 0.02
    got = commanded_step(torch.tensor(v, device=device), torch.tensor(yaw, device=device), 0.02)
    np.testing.assert_allclose(got.cpu().numpy(), want, rtol=1e-6, atol=1e-12)
    # 1 m/s forward for 5 s facing +y, then 5 s facing -y: 10 m of path, no net displacement
    fwd = torch.tensor([[1.0, 0.0]], device=device)
    legs = [commanded_step(fwd, torch.tensor([a], device=device), 5.0) for a in (np.pi / 2, -np.pi / 2)]
    assert torch.linalg.vector_norm(legs[0] + legs[1]).item() == pytest.approx(0.0, abs=1e-6)
    torch.testing.assert_close(legs[0].cpu(), torch.tensor([[0.0, 5.0]]), atol=1e-6, rtol=0)


def test_demote_by_is_checked_when_the_config_is_made():
    from quadwarp.envs.config import CurriculumConfig

    assert CurriculumConfig(demote_by="net").demote_by == "net"
    with pytest.raises(ValueError, match="demote_by must be one of path, net, got 'nowhere'"):
        CurriculumConfig(demote_by="nowhere")
