"""Every shipped recipe (and every ablation override on top of hip_full) parses and instantiates its model and data."""
from pathlib import Path

import lightning as L
import pytest

from hipkit.data.datamodule import BeatDataModule
from hipkit.lightning_cli import HipkitCLI

RECIPES = Path(__file__).parents[1] / "recipes"


def build(tmp_path, *configs: Path) -> HipkitCLI:
    args = [arg for config in configs for arg in ("--config", str(config))]
    return HipkitCLI(args=[*args, "--data.init_args.root", str(tmp_path / "corpus"),
                           "--data.init_args.cache_dir", str(tmp_path / "cache")], run=False)


@pytest.mark.parametrize("recipe", sorted(RECIPES.glob("*.yaml")), ids=lambda p: p.stem)
def test_recipe_instantiates(recipe, tmp_path):
    cli = build(tmp_path, recipe)
    assert isinstance(cli.model, L.LightningModule) and isinstance(cli.datamodule, BeatDataModule)
    assert cli.datamodule.root == tmp_path / "corpus"


@pytest.mark.parametrize("variant", sorted((RECIPES / "variants").glob("*.yaml")), ids=lambda p: p.stem)
def test_variant_over_hip_full_instantiates(variant, tmp_path):
    cli = build(tmp_path, RECIPES / "hip_full.yaml", variant)
    model = cli.model
    if variant.stem == "no_face":
        assert model.face is None and model.fusion.face_dim == 0
    elif variant.stem == "no_pd":
        assert model.pd is None and model.enhancer is None
    elif variant.stem == "no_np":
        assert model.pd.non_periodic is None and model.pd.channels == 10  # the branch module is absent
    else:
        channels = int(variant.stem[1:])
        assert model.pd.channels == channels == model.enhancer.channels


def test_main_recipe_logs_a_rendered_validation_clip(tmp_path):
    from hipkit.export.callback import VideoLoggingCallback

    cli = build(tmp_path, RECIPES / "hip_full.yaml")
    (callback,) = [c for c in cli.trainer.callbacks if isinstance(c, VideoLoggingCallback)]
    assert callback.every_n_epochs == 20
