import pytest
import torch

from hipkit.components.enhancer import BlendedLinear, PeriodicEnhancer
from hipkit.components.periodicity import PhaseParameters
from hipkit.data.layout import BEAT, BEAT2


def test_blended_linear_applies_the_weight_blended_matrix():
    torch.manual_seed(0)
    layer = BlendedLinear(experts=3, in_dim=4, out_dim=2)
    with torch.no_grad():
        layer.bias.normal_()
    x, w = torch.randn(5, 4), torch.softmax(torch.randn(5, 3), dim=-1)
    expected = torch.stack([
        x[m] @ sum(w[m, e] * layer.weight[e] for e in range(3)) + sum(w[m, e] * layer.bias[e] for e in range(3))
        for m in range(5)
    ])
    torch.testing.assert_close(layer(x, w), expected)
    one_hot = torch.eye(3)[[1]].expand(5, 3)
    torch.testing.assert_close(layer(x, one_hot), x @ layer.weight[1] + layer.bias[1])


def test_blended_linear_init_bound_uses_the_product_of_widths():
    layer = BlendedLinear(experts=2, in_dim=6, out_dim=4)
    assert layer.weight.abs().max() <= (6.0 / 24) ** 0.5 and torch.equal(layer.bias, torch.zeros(2, 4))


@pytest.mark.parametrize("gate_input", ["symbols", "phase", "manifold"])
def test_shapes_and_gate_weights_sum_to_one(gate_input):
    torch.manual_seed(0)
    enhancer = PeriodicEnhancer(7, channels=3, lstm_hidden=8, experts=4, gate_hidden=8, expert_hidden=8,
                                gate_input=gate_input)
    element, params = enhancer(torch.randn(2, 12, 7))
    assert element.shape == (2, 12, 141) and all(p.shape == (2, 12, 3) for p in params)
    weights = enhancer.gate_weights(params)
    assert weights.shape == (2, 12, 4)
    torch.testing.assert_close(weights.sum(-1), torch.ones(2, 12))
    assert len(enhancer.experts) == 3 and sum(isinstance(m, torch.nn.Linear) for m in enhancer.gate) == 3


def test_gate_input_changes_what_the_gate_sees():
    with pytest.raises(ValueError, match="gate_input"):
        PeriodicEnhancer(7, gate_input="offset")
    assert PeriodicEnhancer(7, channels=3, gate_input="phase").gate[1].in_features == 3
    assert PeriodicEnhancer(7, channels=3, gate_input="manifold").gate[1].in_features == 6
    assert PeriodicEnhancer(7, channels=3).gate[1].in_features == 12


def test_parameter_loss_sums_mse_and_wraps_the_phase():
    zeros = torch.zeros(1, 2, 1)
    target = PhaseParameters(zeros, zeros, zeros, torch.full((1, 2, 1), -0.49))
    predicted = PhaseParameters(zeros + 1, zeros + 2, zeros, torch.full((1, 2, 1), 0.49))
    torch.testing.assert_close(PeriodicEnhancer.loss(predicted, target), torch.tensor(1.0 + 4.0 + 0.0 + 0.02**2))
    torch.testing.assert_close(PeriodicEnhancer.loss(target, target), torch.tensor(0.0))


def test_gradients_reach_every_enhancer_parameter():
    torch.manual_seed(0)
    enhancer = PeriodicEnhancer(7, channels=3, lstm_hidden=8, experts=4, gate_hidden=8, expert_hidden=8, dropout=0.0)
    element, params = enhancer(torch.randn(2, 12, 7))
    target = PhaseParameters(*(torch.randn(2, 12, 3) for _ in range(4)))
    (element.pow(2).mean() + enhancer.loss(params, target)).backward()
    missing = [n for n, p in enhancer.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert missing == []


@pytest.mark.parametrize("detach", [True, False])
def test_parameter_loss_reaches_the_fused_features_only_without_the_detach(detach):
    torch.manual_seed(0)
    enhancer = PeriodicEnhancer(7, channels=3, lstm_hidden=8, experts=4, gate_hidden=8, expert_hidden=8, dropout=0.0,
                                detach_features=detach)
    h = torch.randn(2, 12, 7, requires_grad=True)
    element, params = enhancer(h)
    target = PhaseParameters(*(torch.randn(2, 12, 3) for _ in range(4)))
    parameter_grad, = torch.autograd.grad(enhancer.loss(params, target), h, allow_unused=True, retain_graph=True)
    element_grad, = torch.autograd.grad(element.pow(2).mean(), h)
    assert (parameter_grad is None) == detach and element_grad.abs().sum() > 0
    if not detach:
        assert parameter_grad.abs().sum() > 0


def test_wrong_input_width_is_reported():
    with pytest.raises(ValueError, match=r"h\^fus \(B, T, 7\)"):
        PeriodicEnhancer(7)(torch.randn(2, 12, 6))


@pytest.mark.parametrize("gate_input, invariant", [("symbols_circular", True), ("manifold", True),
                                                   ("symbols", False), ("phase", False)])
def test_which_gates_are_unchanged_when_a_whole_cycle_is_added_to_the_phase(gate_input, invariant):
    torch.manual_seed(0)
    enhancer = PeriodicEnhancer(7, channels=3, experts=4, gate_hidden=8, gate_input=gate_input).eval()
    a, f, b, s = torch.rand(4, 2, 5, 3).unbind(0)
    weights = enhancer.gate_weights(PhaseParameters(a, f, b, s))
    shifted = [enhancer.gate_weights(PhaseParameters(a, f, b, s + cycles)) for cycles in (1.0, -3.0)]
    assert all(torch.allclose(weights, w, atol=1e-5) == invariant for w in shifted)
    if gate_input == "symbols_circular":
        assert enhancer.gate[1].in_features == 15


def test_body_and_hands_mixtures_write_their_own_channels_and_default_is_one_mixture():
    torch.manual_seed(0)
    whole = PeriodicEnhancer(7, channels=3, experts=4, gate_hidden=8, expert_hidden=8)
    assert whole.mixtures == "whole" and not hasattr(whole, "hand_gate")  # the paper's one E_w and one D_w
    assert whole.experts[-1].weight.shape == (4, 8, 141)
    parts = PeriodicEnhancer(7, channels=3, experts=4, gate_hidden=8, expert_hidden=8, mixtures="body_hands").eval()
    assert parts.experts[-1].weight.shape == (4, 8, 27) and parts.hand_experts[-1].weight.shape == (4, 8, 114)
    with torch.no_grad():  # silence the hands' mixture: only the body channels of the element may move
        parts.hand_experts[-1].weight.zero_()
        parts.hand_experts[-1].bias.zero_()
    element, params = parts(torch.randn(2, 5, 7))
    body, hands = BEAT.split(element)
    assert element.shape == (2, 5, 141) and params.A.shape == (2, 5, 3)
    assert torch.all(hands == 0) and torch.all(body.abs().sum(-1) > 0)
    with pytest.raises(ValueError, match="mixtures must be 'whole' or 'body_hands'"):
        PeriodicEnhancer(7, mixtures="body_and_hands")
    assert PeriodicEnhancer(7, out_dim=141).experts[-1].weight.shape[-1] == 141  # run configs from before layouts
    with pytest.raises(ValueError, match="out_dim=30 must be the width of the pose layout 'beat' \\(141\\)"):
        PeriodicEnhancer(7, out_dim=30)


def test_mixtures_follow_the_pose_layout():
    parts = PeriodicEnhancer(7, channels=3, experts=2, gate_hidden=8, expert_hidden=8, mixtures="body_hands",
                             layout="beat2")
    assert parts.experts[-1].weight.shape == (2, 8, 153) and parts.hand_experts[-1].weight.shape == (2, 8, 180)
    parts.eval()
    with torch.no_grad():  # silence the hands' mixture: the finger columns stay 0, translation and jaw move
        parts.hand_experts[-1].weight.zero_()
        parts.hand_experts[-1].bias.zero_()
        element, _ = parts(torch.randn(2, 5, 7))
    assert element.shape == (2, 5, 333)
    assert torch.all(element[..., BEAT2.groups["hands"]] == 0)
    assert torch.all(element[..., BEAT2.groups["translation"]] != 0) and torch.all(element[..., BEAT2.groups["jaw"]] != 0)
