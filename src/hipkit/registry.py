"""The plugin registry: imports hipkit's own modules and every ``hipkit.plugins`` entry point.

jsonargparse resolves short class names (``class_path: HIP``) only among classes that are already imported,
so ``load_plugins`` must run before any parser is built. Built-in modules are found by walking the packages,
so a new module cannot be forgotten; third-party packages declare

    [project.entry-points."hipkit.plugins"]
    my_plugin = "my_package.module"

and every class in that module is registered by its base class.
"""
from __future__ import annotations

import difflib
import importlib
import inspect
import pkgutil
from dataclasses import dataclass
from importlib.metadata import entry_points

ENTRY_POINT_GROUP = "hipkit.plugins"
_BUILTIN_PACKAGES = ("hipkit.data", "hipkit.audio", "hipkit.components", "hipkit.systems", "hipkit.metrics")


@dataclass(frozen=True)
class Plugin:
    kind: str
    name: str
    cls: type
    source: str  # "hipkit" or the entry point's distribution name

    @property
    def summary(self) -> str:
        doc = inspect.getdoc(self.cls) or ""
        return doc.strip().splitlines()[0] if doc.strip() else ""


def _kinds() -> list[tuple[str, type]]:
    """(kind, base class) pairs, most specific first."""
    import lightning as L
    import torchmetrics

    from hipkit.audio.base import AudioEncoder
    from hipkit.components.base import Component
    from hipkit.systems.base import System

    return [
        ("data modules", L.LightningDataModule),
        ("audio encoders", AudioEncoder),
        ("systems", System),
        ("components", Component),
        ("metrics", torchmetrics.Metric),
    ]


def _kind_of(cls: type, kinds: list[tuple[str, type]]) -> str | None:
    for kind, base in kinds:
        if issubclass(cls, base) and cls is not base and not inspect.isabstract(cls):
            return kind
    return None


def _builtin_modules() -> list[str]:
    names = []
    for package_name in _BUILTIN_PACKAGES:
        package = importlib.import_module(package_name)
        names += [m.name for m in pkgutil.walk_packages(package.__path__, package_name + ".")]
    return names


_REGISTRY: dict[str, Plugin] | None = None


def load_plugins() -> dict[str, Plugin]:
    """Import built-ins and entry points once; return {class name: Plugin}. Duplicate names fail loudly."""
    global _REGISTRY
    if _REGISTRY is not None:
        return _REGISTRY
    kinds = _kinds()
    modules = [(name, "hipkit") for name in _builtin_modules()]
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        modules.append((ep.value.split(":")[0], ep.dist.name if ep.dist else ep.name))
    registry: dict[str, Plugin] = {}
    for module_name, source in modules:
        module = importlib.import_module(module_name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ != module.__name__ or cls.__name__.startswith("_"):
                continue
            kind = _kind_of(cls, kinds)
            if kind is None:
                continue
            if cls.__name__ in registry and registry[cls.__name__].cls is not cls:
                other = registry[cls.__name__].cls
                raise RuntimeError(
                    f"Two plugins are named {cls.__name__!r}: {other.__module__} and {cls.__module__}; rename one."
                )
            registry[cls.__name__] = Plugin(kind, cls.__name__, cls, source)
    _REGISTRY = registry
    return registry


def unknown_name(name: str, kind: str | None = None, where: str = "") -> str:
    """The message for a ``name`` that is not registered: the valid names (of ``kind``), closest matches first."""
    registry = load_plugins()
    valid = sorted(p.name for p in registry.values() if kind is None or p.kind == kind)
    closest = difflib.get_close_matches(name, valid, n=5, cutoff=0.5)
    names = closest + [n for n in valid if n not in closest]
    return (f"{where + ': ' if where else ''}unknown {kind or 'component'} {name!r}. Valid names "
            f"({'closest first' if closest else 'hipkit list describes them'}): {', '.join(names)}")


def resolve(name: str, kind: str | None = None) -> type:
    """The class registered as ``name``; an unknown name fails with the list of valid names, closest first."""
    plugin = load_plugins().get(name)
    if plugin is None or (kind is not None and plugin.kind != kind):
        raise KeyError(unknown_name(name, kind))
    return plugin.cls


def by_kind() -> dict[str, list[Plugin]]:
    groups: dict[str, list[Plugin]] = {kind: [] for kind, _ in _kinds()}
    for plugin in sorted(load_plugins().values(), key=lambda p: p.name):
        groups[plugin.kind].append(plugin)
    return groups
