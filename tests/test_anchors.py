"""The anchors (nnsmc/studies/anchors, run by benchmarks/anchors.py and `nnsmc bench --anchors`): the
PyTorch NNSMC is the same step as nnsmc's (else its timing compares different work), and the regression
check flags a ratio worse by more than 10 %."""

import numpy as np
import pytest

import nnsmc
from nnsmc.studies.anchors import report as anchors


@pytest.fixture
def anchor_torch():
    pytest.importorskip("torch")
    from nnsmc.studies.anchors import pytorch

    return pytorch


@pytest.mark.parametrize("name, options", [("cnnsmc", {}), ("dnnsmc", {}), ("scnnsmc", {}),
                                           ("cnnsmc", {"preset": "paper"}), ("sdnnsmc", {"preset": "paper"})])
def test_the_pytorch_step_gives_nnsmcs_torques_over_a_thousand_steps(anchor_torch, name, options):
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


def test_the_anchor_refuses_a_law_it_does_not_write(anchor_torch):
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


def _report(call: float, loop: float, torch_over: float, reacher_over: float) -> dict:
    """A report holding one ratio of each kind the check reads: a call's, the loop's, PyTorch's, Gymnasium's."""
    return {"calls": [{"arm": "a", "call": "m / crba", "ratio": call}],
            "closed_loop": [{"arm": "a", "nnsmc_over_mujoco_loop": loop}],
            "torch": [{"arm": "a", "controller": "cnnsmc", "torch_over_nnsmc": torch_over}],
            "gym": {"envs": [{"env": "nnsmc/ArmPayload-v0", "step_over_nnsmc": 1.0},
                             {"env": "Reacher-v5", "step_over_nnsmc": reacher_over}]}}


@pytest.mark.parametrize("kind", range(4))
def test_each_kind_of_ratio_is_flagged_at_eleven_percent_worse_and_not_at_nine(kind):
    """Worse reads each ratio its own way: a call's time over Pinocchio's up, the loop's real-time factor
    over MuJoCo's down, PyTorch's step time over nnsmc's down, Gymnasium's step time over nnsmc's down."""
    base = [2.0, 3.0, 150.0, 3.2]
    names = ["a m / crba", "a closed loop / mj_step loop", "a cnnsmc step / PyTorch's", "gym step / Reacher-v5's"]

    def made_worse(by: float) -> dict:
        values = list(base)
        values[kind] = base[kind] * (1 + by) if kind == 0 else base[kind] / (1 + by)
        return _report(*values)

    baseline = _report(*base)
    assert [line.split(":")[0] for line in anchors.worse(made_worse(0.11), baseline)] == [names[kind]]
    assert anchors.worse(made_worse(0.09), baseline) == []
    assert anchors.worse(made_worse(-0.5), baseline) == []         # better by half: nothing to say


def test_the_comparison_names_the_baseline_and_each_flagged_ratio():
    against = anchors.against_baseline(_report(2.3, 3.0, 150.0, 3.2), _report(2.0, 3.0, 150.0, 3.2) | {"date": "d"},
                                       "base.json")
    assert against == {"file": "base.json", "date": "d", "worse": ["a m / crba: 2.3 against 2 before (+15%)"]}
    assert anchors.comparison(against).splitlines() == ["Worse than base.json (d) by more than 10 %:",
                                                        "- a m / crba: 2.3 against 2 before (+15%)"]
    assert anchors.comparison(against | {"worse": []}).splitlines()[1:] == ["- none"]
