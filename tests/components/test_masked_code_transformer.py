import torch

from hipkit.components.masked_code_transformer import MaskedCodeTransformer, decoding_counts, mask_count


def small(seed=0):
    torch.manual_seed(seed)
    return MaskedCodeTransformer(codes=8, groups=4, condition_dim=6, width=16, layers=1, heads=2, speakers=3).eval()


def test_training_mask_counts_follow_the_cosine_schedule():
    # 16 tokens: ceil(16 cos(pi r / 2)); r = 0 -> 16, 0.5 -> ceil(11.31) = 12, 0.9 -> ceil(2.50) = 3, 0.999 -> 1
    assert mask_count(torch.tensor([0.0, 0.5, 0.9, 0.999]), 16).tolist() == [16, 12, 3, 1]


def test_decoding_counts_by_hand():
    # floor(16 cos(pi t / 16)), t = 1..8: 15.69, 14.78, 13.30, 11.31, 8.89, 6.12, 3.12, 0
    assert decoding_counts(16, 8) == [15, 14, 13, 11, 8, 6, 3, 0]
    # 4 tokens: floor gives 3, 3, 3, 2, ... but each iteration fills at least one
    assert decoding_counts(4, 8) == [3, 2, 1, 0, 0, 0, 0, 0]


def test_the_loss_masks_the_scheduled_number_of_tokens_per_clip_and_scores_only_them():
    model, seen = small(), {}
    codes = torch.randint(0, 8, (3, 5, 4), generator=torch.Generator().manual_seed(1))
    condition, speaker = torch.randn(3, 5, 6), torch.tensor([0, 1, 2])
    original = model.forward

    def spy(tokens, c, s):
        seen["tokens"], seen["logits"] = tokens, original(tokens, c, s)
        return seen["logits"]

    model.forward = spy
    torch.manual_seed(7)
    expected = mask_count(torch.rand(3), 20)
    torch.manual_seed(7)
    loss = model.loss(codes, condition, speaker)
    masked = seen["tokens"] == 8
    assert masked.flatten(1).sum(1).tolist() == expected.tolist()
    assert torch.equal(seen["tokens"][~masked], codes[~masked])
    naive = torch.stack([torch.nn.functional.cross_entropy(seen["logits"][i, j, g][None], codes[i, j, g][None])
                         for i, j, g in masked.nonzero().tolist()]).mean()
    torch.testing.assert_close(loss, naive)


def test_decoding_fills_every_position_in_the_scheduled_steps_and_is_seeded():
    model, inputs = small(), []
    original = model.forward

    def spy(tokens, c, s):
        inputs.append(int((tokens == 8).sum()))
        return original(tokens, c, s)

    model.forward = spy
    condition, speaker = torch.randn(2, 4, 6), torch.tensor([0, 2])  # 2 clips x 16 tokens
    torch.manual_seed(0)
    codes = model.decode(condition, speaker, iterations=8)
    assert inputs == [2 * n for n in [16, 15, 14, 13, 11, 8, 6, 3]]  # masked tokens entering each iteration
    assert codes.shape == (2, 4, 4) and int(codes.min()) >= 0 and int(codes.max()) < 8
    model.forward = original
    torch.manual_seed(0)
    assert torch.equal(model.decode(condition, speaker), codes)
    torch.manual_seed(1)
    assert not torch.equal(model.decode(condition, speaker), codes)


def test_near_greedy_decoding_without_choice_noise_ignores_the_seed():
    model = small()
    condition, speaker = torch.randn(1, 4, 6), torch.tensor([1])
    outputs = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        outputs.append(model.decode(condition, speaker, temperature=1e-6, choice_temperature=0.0))
    assert torch.equal(outputs[0], outputs[1])
