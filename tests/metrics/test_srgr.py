import pytest
import torch

from hipkit.metrics.srgr import SRGR, srgr_hits


def sequence_with_hits(frames: int, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """gt zeros; pred has joints 0..k-1 off by L1 = 3.9 (hit) and the rest by L1 = 4.0 (miss, strict <)."""
    gt = torch.zeros(frames, 47, 3, dtype=torch.float64)
    pred = gt.clone()
    pred[:, :k, 0] = 3.9
    pred[:, k:, :] = torch.tensor([1.0, 1.5, 1.5], dtype=torch.float64)
    return pred.view(frames, 141), gt.view(frames, 141)


@pytest.mark.parametrize("k", [0, 5, 47])
def test_exactly_k_joints_hit(k):
    pred, gt = sequence_with_hits(6, k)
    semantic = torch.full((6,), 0.5, dtype=torch.float64)
    metric = SRGR()
    metric.update(pred[None], gt[None], semantic[None])
    assert metric.compute().item() == pytest.approx(k / 47 * 0.5 / 0.165)


def test_official_l1_vs_corrected_l2():
    gt = torch.zeros(1, 141, dtype=torch.float64)
    pred = gt.clone()
    pred[0, :3] = 2.0  # joint 0: L1 = 6 (miss), L2 = 3.46 (hit); other joints exact (hit)
    assert srgr_hits(pred, gt, None, mode="official").item() == 46
    assert srgr_hits(pred, gt, None, mode="corrected").item() == 47


def test_frame_weighted_over_files_and_merge():
    pred_a, gt_a = sequence_with_hits(10, 47)  # all hit
    pred_b, gt_b = sequence_with_hits(30, 0)  # none hit
    ones_a, ones_b = torch.ones(1, 10), torch.ones(1, 30)
    whole, part = SRGR(), SRGR()
    whole.update(pred_a[None], gt_a[None], ones_a)
    whole.update(pred_b[None], gt_b[None], ones_b)
    part.update(pred_b[None], gt_b[None], ones_b)
    other = SRGR()
    other.update(pred_a[None], gt_a[None], ones_a)
    part.merge_state(other)
    expected = (10 * 47 / 0.165) / (40 * 47)  # frame-weighted, not (1/0.165 + 0) / 2
    assert whole.compute().item() == pytest.approx(expected)
    assert part.compute().item() == pytest.approx(expected)


def test_semantic_zero_frames_do_not_count_and_none_is_plain_pck():
    pred, gt = sequence_with_hits(4, 47)
    semantic = torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=torch.float64)
    assert srgr_hits(pred, gt, semantic).item() == pytest.approx(47 / 0.165)
    assert srgr_hits(pred, gt, None).item() == 4 * 47


def test_bad_input_errors():
    metric = SRGR()
    with pytest.raises(ValueError, match=r"\(T, 141\) \(47 joints x 3\)"):
        metric.update(torch.zeros(1, 5, 138), torch.zeros(1, 5, 138), torch.zeros(1, 5))
    with pytest.raises(ValueError, match="semantic must have shape"):
        metric.update(torch.zeros(1, 5, 141), torch.zeros(1, 5, 141), torch.zeros(1, 4))
    with pytest.raises(ValueError, match="before any update"):
        metric.compute()
