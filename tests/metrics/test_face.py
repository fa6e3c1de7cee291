import pytest
import torch

from hipkit.metrics.face import FAD, LAD, LVD, FaceVertexMSE, lip_indices

NAMES = ["eyeBlinkLeft", "jawOpen", "mouthClose", "browInnerUp"]


def pair() -> tuple[torch.Tensor, torch.Tensor]:
    target = torch.zeros(1, 2, 4, dtype=torch.float64)
    pred = target.clone()
    pred[0, 0] = torch.tensor([1.0, 0.5, 0.0, 2.0])
    pred[0, 1] = torch.tensor([0.0, 0.5, 1.0, 0.0])
    return pred, target  # squared errors: lips 0.25 + 0.25 + 1 = 1.5; all 1.5 + 1 + 4 = 6.5


def test_lip_channels_selected_by_name():
    assert lip_indices(NAMES) == [1, 2]
    assert lip_indices(["JawOpen", "MouthSmileLeft", "cheekPuff"]) == [0, 1]
    with pytest.raises(ValueError, match="no face channel name starts with"):
        lip_indices(["eyeBlinkLeft"])


def test_lad_fad_hand_values_both_reductions():
    pred, target = pair()
    lad, fad = LAD(NAMES), FAD()
    lad.update(pred, target), fad.update(pred, target)
    assert lad.compute().item() == pytest.approx(1.5 / (2 * 2))
    assert fad.compute().item() == pytest.approx(6.5 / (2 * 4))
    lad_sum = LAD(NAMES, reduction="sum_dims")
    lad_sum.update(pred, target)
    assert lad_sum.compute().item() == pytest.approx(1.5 / 2)


def test_normalised_space_divides_by_std():
    pred, target = pair()
    fad = FAD(space="normalised", mean=[5.0] * 4, std=[2.0] * 4)
    fad.update(pred, target)
    assert fad.compute().item() == pytest.approx(6.5 / 4 / 8)
    with pytest.raises(ValueError, match="needs the face mean and std"):
        FAD(space="normalised")


def test_vertex_mse_and_lvd_forms():
    target = torch.zeros(1, 3, 1, 2, dtype=torch.float64)
    target[0, :, 0, 0] = torch.tensor([0.0, 1.0, 3.0])  # Δgt = 1, 2 on channel 0
    pred = torch.zeros_like(target)
    pred[0, :, 0, 0] = torch.tensor([1.0, 1.0, 1.0])  # Δpred = 0, 0
    mse, evt, e24 = FaceVertexMSE(), LVD("evt"), LVD("e24")
    for metric in (mse, evt, e24):
        metric.update(pred, target)
    assert mse.compute().item() == pytest.approx((1 + 0 + 4) / (3 * 2))
    assert evt.compute().item() == pytest.approx((1 + 2) / (3 * 2))
    # e24: |(pred[1:] - gt[:-1]) - Δgt| = |(1 - 0) - 1|, |(1 - 1) - 2| = 0, 2 over 2·2 values, · T = 3, / T
    assert e24.compute().item() == pytest.approx(2 / 4)


def test_merge_and_errors():
    pred, target = pair()
    whole, a, b = FAD(), FAD(), FAD()
    whole.update(torch.cat([pred, target]), torch.cat([target, target]))
    a.update(pred, target), b.update(target, target)
    a.merge_state(b)
    assert a.compute().item() == pytest.approx(whole.compute().item())
    with pytest.raises(ValueError, match=r"\(B, T, \.\.\.\)"):
        FAD().update(torch.zeros(2, 4), torch.zeros(2, 4))
    with pytest.raises(ValueError, match="face channel 7 selected"):
        FAD(dims=[7]).update(pred, target)
    with pytest.raises(ValueError, match="form"):
        LVD("new")
