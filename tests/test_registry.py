"""The plugin registry: built-ins, entry-point plugins, short names from YAML, clear errors."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hipkit.registry import by_kind, load_plugins, resolve

PLUGIN_MODULE = '''
"""A third-party plugin module."""
import lightning as L
import torch

from hipkit.components.base import Component


class ToyPlugin(Component):
    """A toy component shipped by another package."""

    def __init__(self, width: int = 3):
        super().__init__()
        self.layer = torch.nn.Linear(width, width)


class ToyData(L.LightningDataModule):
    """A toy data module shipped by another package."""
'''


def make_distribution(root: Path) -> None:
    """A minimal installed distribution (package + dist-info with an entry point), as pip would leave it."""
    (root / "toy_hipkit_plugin").mkdir()
    (root / "toy_hipkit_plugin" / "__init__.py").write_text(PLUGIN_MODULE)
    info = root / "toy_hipkit_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-hipkit-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[hipkit.plugins]\ntoy = toy_hipkit_plugin\n")


def run_python(code: str, root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(root), "WANDB_MODE": "disabled"}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, cwd=root,
                          capture_output=True, text=True, timeout=120)


def test_entry_point_plugin_is_listed_and_usable_from_yaml(tmp_path):
    make_distribution(tmp_path)
    (tmp_path / "recipe.yaml").write_text("model:\n  class_path: ToyPlugin\n  init_args:\n    width: 5\n"
                                          "data:\n  class_path: ToyData\n")
    listed = run_python("from hipkit.cli import main; main(['list'])", tmp_path)
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    component_block = lines[lines.index("components:"):]
    assert any("ToyPlugin" in line and "A toy component shipped by another package." in line
               and "[toy-hipkit-plugin]" in line for line in component_block)
    built = run_python("""
        from hipkit.lightning_cli import HipkitCLI
        cli = HipkitCLI(args=['--config', 'recipe.yaml'], run=False)
        print(type(cli.model).__name__, cli.model.layer.in_features, type(cli.datamodule).__name__)
    """, tmp_path)
    assert built.returncode == 0, built.stderr
    assert built.stdout.split() == ["ToyPlugin", "5", "ToyData"]


def test_unknown_name_lists_valid_names_closest_first():
    with pytest.raises(KeyError) as error:
        resolve("NoSuchThing", kind="systems")
    message = str(error.value)
    assert "unknown systems 'NoSuchThing'" in message and "CaMN" in message and "HIP" in message
    with pytest.raises(KeyError) as error:
        resolve("CaMNN", kind="systems")
    assert "Valid names (closest first): CaMN, " in str(error.value)


def test_builtin_kinds_are_classified_by_base_class():
    from hipkit.audio.base import AudioEncoder
    from hipkit.components.base import Component
    from hipkit.systems.base import System

    bases = {"audio encoders": AudioEncoder, "components": Component, "systems": System}
    for kind, plugins in by_kind().items():
        for plugin in plugins:
            assert plugin.kind == kind
            if kind in bases:
                assert issubclass(plugin.cls, bases[kind])
    assert all(p.source == "hipkit" for p in load_plugins().values())
