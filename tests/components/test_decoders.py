import pytest
import torch

from hipkit.components.decoders import BodyDecoder, HandDecoder
from hipkit.data.layout import BEAT, BEAT2


def test_body_and_hand_shapes_and_depths():
    torch.manual_seed(0)
    h = torch.randn(2, 12, 7)
    body, hands = BodyDecoder(7, hidden=8), HandDecoder(7, hidden=8)
    body_pose = body(h)
    hand_pose = hands(h, body_pose)
    assert body_pose.shape == (2, 12, 27) and hand_pose.shape == (2, 12, 114)
    assert (len(body.tcn.blocks), len(hands.tcn.blocks)) == (2, 4)
    pose = BEAT.merge(body_pose, hand_pose)
    assert pose.shape == (2, 12, 141)
    assert torch.equal(BEAT.split(pose)[0], body_pose)


def test_decoders_follow_the_pose_layout():
    h = torch.randn(2, 12, 7)
    body, hands = BodyDecoder(7, hidden=8, layout="beat2"), HandDecoder(7, hidden=8, layout="beat2")
    body_pose = body(h)
    hand_pose = hands(h, body_pose)
    assert body_pose.shape == (2, 12, 153) and hand_pose.shape == (2, 12, 180)
    assert BEAT2.merge(body_pose, hand_pose).shape == (2, 12, 333)
    with pytest.raises(ValueError, match="unknown pose layout 'beat3'; known layouts: beat, beat2"):
        BodyDecoder(7, layout="beat3")


def test_hands_are_conditioned_on_the_body():
    torch.manual_seed(0)
    hands = HandDecoder(7, hidden=8).eval()
    h, body = torch.randn(2, 12, 7), torch.randn(2, 12, 27)
    assert not torch.allclose(hands(h, body), hands(h, body + 1))
    with pytest.raises(ValueError, match=r"condition \(B, T, 27\)"):
        hands(h)


def test_wrong_feature_width_is_reported():
    with pytest.raises(ValueError, match=r"BodyDecoder expects features \(B, T, 7\)"):
        BodyDecoder(7, hidden=8)(torch.randn(2, 12, 6))
