"""The anchors of benchmarks/anchors.py: the PyTorch NNSMC is the same step as nnsmc's (else its timing
compares different work), and the regression check flags a ratio worse by more than 10 %."""

import sys
from pathlib import Path

import numpy as np
import pytest

import nnsmc

pytest.importorskip("torch")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import anchor_torch  # noqa: E402
import anchors  # noqa: E402


@pytest.mark.parametrize("name, options", [("cnnsmc", {}), ("dnnsmc", {}), ("scnnsmc", {}),
                                           ("cnnsmc", {"preset": "paper"}), ("sdnnsmc", {"preset": "paper"})])
def test_the_pytorch_step_gives_nnsmcs_torques_over_a_thousand_steps(name, options):
    robot = nnsmc.builtin_robot("direct-drive")
    ours = nnsmc.make_controller(name, robot, 3, **options)
    theirs = anchor_torch.TorchNNSMC(ours)
    samples = anchor_torch.inputs(robot, 1000)
    ours_tau = np.array([ours.step(*s) for s in samples])
    torch_tau = np.array([theirs.step(*s) for s in samples])
    assert np.max(np.abs(ours_tau)) > 1.0                   # the law is at work, not idle at zero
    assert not np.allclose(ours.w_out, anchor_torch.TorchNNSMC(nnsmc.make_controller(name, robot, 3, **options))
                           .w_out.detach().numpy())          # and the network learned
    np.testing.assert_allclose(torch_tau, ours_tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(theirs.w_out.detach().numpy(), ours.w_out, rtol=0, atol=1e-9)


def test_the_anchor_refuses_a_law_it_does_not_write():
    with pytest.raises(ValueError, match="constant nominal inertia"):
        anchor_torch.TorchNNSMC(nnsmc.make_controller("cnnsmc", nnsmc.builtin_robot("panda"), 0))


def test_a_ratio_worse_by_more_than_ten_percent_is_named():
    before = {"calls": [{"arm": "a", "call": "m / crba", "ratio": 2.0}, {"arm": "a", "call": "g / gg", "ratio": 2.0}],
              "closed_loop": [{"arm": "a", "nnsmc_over_mujoco_loop": 3.0}]}
    now = {"calls": [{"arm": "a", "call": "m / crba", "ratio": 2.3}, {"arm": "a", "call": "g / gg", "ratio": 2.1}],
           "closed_loop": [{"arm": "a", "nnsmc_over_mujoco_loop": 2.5}]}
    flagged = anchors.worse(now, before)
    assert [line.split(":")[0] for line in flagged] == ["a m / crba", "a closed loop / mj_step loop"]
    assert anchors.worse(before, before) == []
