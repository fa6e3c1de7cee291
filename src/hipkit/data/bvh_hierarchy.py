"""The HIERARCHY section of a BVH file: ``BvhSkeleton`` and its text form (parse and format).

Joints are kept in file (depth-first) order, so every parent precedes its children and the motion-row columns of a
joint follow from the channel counts of the joints before it. One ROOT per file (BEAT and most tools write one).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


def check_channel_names(channels: Sequence[str], where: str) -> None:
    """Raise ValueError naming ``where`` when a channel is not one of the six BVH channel names."""
    unknown = [c for c in channels if c not in POSITION_CHANNELS + ROTATION_CHANNELS]
    if unknown:
        raise ValueError(f"{where}: unknown channel names {unknown}; expected some of "
                         f"{list(POSITION_CHANNELS + ROTATION_CHANNELS)}")


@dataclass
class BvhSkeleton:
    """Joint hierarchy: ``names`` / ``parents`` (-1 for the root) / ``offsets`` (J, 3) / ``channels`` as declared.

    ``end_sites[j]`` is the End Site offset (3,) of joint j, where the file has one.
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    channels: list[list[str]]
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.offsets = np.asarray(self.offsets, dtype=np.float64)
        count = len(self.names)
        if len(self.parents) != count or len(self.channels) != count or self.offsets.shape != (count, 3):
            raise ValueError(f"BvhSkeleton: names ({count}), parents ({len(self.parents)}), channels "
                             f"({len(self.channels)}) and offsets {self.offsets.shape} must describe the same joints")
        for j, parent in enumerate(self.parents):
            if (j == 0 and parent != -1) or (j > 0 and not 0 <= parent < j):
                raise ValueError(f"BvhSkeleton: joint {self.names[j]!r} has parent {parent}; expected the root first "
                                 "(parent -1) and every other parent listed before its child")
            check_channel_names(self.channels[j], f"BvhSkeleton joint {self.names[j]!r}")

    @property
    def num_channels(self) -> int:
        """Values per motion row (228 for BEAT)."""
        return sum(len(c) for c in self.channels)

    def index(self, names: Sequence[str]) -> np.ndarray:
        """(len(names),) joint indices; raises ValueError listing every missing joint."""
        lookup = {name: i for i, name in enumerate(self.names)}
        missing = [n for n in names if n not in lookup]
        if missing:
            raise ValueError(f"BVH skeleton has no joint(s) {missing}; its {len(self.names)} joints: {self.names}")
        return np.array([lookup[n] for n in names], dtype=np.int64)

    def channel_columns(self, kind: str = "rotation") -> list[np.ndarray]:
        """Per joint, the motion-row columns of its ``"rotation"`` or ``"position"`` channels, in declared order."""
        wanted = {"rotation": ROTATION_CHANNELS, "position": POSITION_CHANNELS}.get(kind)
        if wanted is None:
            raise ValueError(f"channel_columns: kind must be 'rotation' or 'position', got {kind!r}")
        starts = np.cumsum([0] + [len(c) for c in self.channels[:-1]])
        return [start + np.array([k for k, c in enumerate(chans) if c in wanted], dtype=np.int64)
                for start, chans in zip(starts, self.channels)]

    def rotation_order(self, joint: int) -> str:
        """Axes of joint ``joint``'s rotation channels in declared order, e.g. ``"ZXY"`` ("" when it has none)."""
        return "".join(c[0] for c in self.channels[joint] if c in ROTATION_CHANNELS)

    def rotation_columns(self, names: Sequence[str]) -> np.ndarray:
        """(3 * len(names),) columns of the named joints' 3 rotation channels, joint after joint, as declared."""
        per_joint = self.channel_columns("rotation")
        columns = [per_joint[j] for j in self.index(names)]
        bad = [n for n, c in zip(names, columns) if len(c) != 3]
        if bad:
            raise ValueError(f"BVH joints {bad} do not have exactly 3 rotation channels")
        return np.concatenate(columns) if columns else np.zeros(0, dtype=np.int64)


def _numbers(text: str, count: int, where: str) -> list[float]:
    try:
        values = [float(t) for t in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not np.isfinite(values).all():
        raise ValueError(f"{where}: expected {count} finite number(s), got {text!r}")
    return values


def parse_hierarchy(lines, path: str) -> tuple[BvhSkeleton, int, float, int]:
    """Header lines (an iterable of ``str``) up to ``Frame Time:`` -> (skeleton, Frames:, Frame Time:, line count)."""
    names, parents, offsets, channels, end_sites = [], [], [], [], {}
    stack: list[int] = []  # open blocks: a joint index, or -1 for an End Site
    pending = None  # the block that the next "{" opens
    section = None  # None -> "HIERARCHY" -> "MOTION"
    frames = None
    for number, raw in enumerate(lines):
        line = raw.strip().lstrip("\ufeff")  # tolerate a UTF-8 byte-order mark
        where = f"{path}:{number + 1}"
        keyword, _, rest = line.replace("\t", " ").partition(" ")
        if not line:
            continue
        if section is None and keyword != "HIERARCHY":
            raise ValueError(f"{path}: no HIERARCHY section; the first line is {line[:40]!r}")
        if keyword == "HIERARCHY" and section is None:
            section = "HIERARCHY"
        elif section == "MOTION" and line.startswith("Frames:") and frames is None:
            frames = _numbers(line[len("Frames:"):], 1, f"{where} Frames:")[0]
            if frames != int(frames) or frames < 0:
                raise ValueError(f"{where}: Frames: must be a whole number >= 0, got {line!r}")
        elif section == "MOTION" and line.startswith("Frame Time:") and frames is not None:
            frame_time = _numbers(line[len("Frame Time:"):], 1, f"{where} Frame Time:")[0]
            return BvhSkeleton(names, parents, np.array(offsets).reshape(-1, 3), channels, end_sites), \
                int(frames), frame_time, number + 1
        elif section == "MOTION":
            raise ValueError(f"{where}: expected 'Frames: <n>' then 'Frame Time: <seconds>' after MOTION, got {line!r}")
        elif keyword == "ROOT" and names and not stack:
            raise ValueError(f"{where}: a second ROOT; only one ROOT per file is supported")
        elif (keyword == "ROOT" and not names or keyword == "JOINT" and stack and stack[-1] >= 0) and rest.strip() \
                and pending is None:
            parents.append(stack[-1] if stack else -1)
            names.append(rest.strip())
            offsets.append([0.0, 0.0, 0.0])
            channels.append([])
            pending = len(names) - 1
        elif keyword == "End" and rest.strip() == "Site" and stack and stack[-1] >= 0 and pending is None:
            pending = -1
        elif line == "{" and pending is not None:
            stack.append(pending)
            pending = None
        elif line == "}" and stack:
            stack.pop()
        elif keyword == "OFFSET" and stack:
            values = _numbers(rest, 3, f"{where} OFFSET")
            if stack[-1] == -1:
                end_sites[stack[-2]] = np.array(values)
            else:
                offsets[stack[-1]] = values
        elif keyword == "CHANNELS" and stack and stack[-1] >= 0:
            count, *declared = rest.split() or [""]
            if not count.isdigit() or int(count) != len(declared):
                raise ValueError(f"{where}: expected 'CHANNELS <n> <n channel names>', got {line!r}")
            check_channel_names(declared, where)
            channels[stack[-1]] = declared
        elif keyword == "MOTION" and names and not stack:
            section = "MOTION"
        else:
            raise ValueError(f"{where}: unexpected line {line[:60]!r} in the HIERARCHY section")
    raise ValueError(f"{path}: no complete MOTION section (expected MOTION, 'Frames: <n>', 'Frame Time: <s>')")


def format_hierarchy(skeleton: BvhSkeleton) -> list[str]:
    """HIERARCHY text lines (tab-indented); joints must be in depth-first order, as ``BvhSkeleton`` keeps them."""
    out = ["HIERARCHY"]
    stack: list[int] = []

    def close() -> None:
        joint = stack.pop()
        tabs = "\t" * (len(stack) + 1)
        if joint in skeleton.end_sites:
            out.extend([f"{tabs}End Site", f"{tabs}{{", f"{tabs}\tOFFSET {_fmt(skeleton.end_sites[joint])}",
                        f"{tabs}}}"])
        out.append("\t" * len(stack) + "}")

    for j, (name, parent) in enumerate(zip(skeleton.names, skeleton.parents)):
        while stack and stack[-1] != parent:
            close()
        if parent != -1 and not stack:
            raise ValueError(f"BVH hierarchy: joint {name!r} comes after its parent's block was closed; joints must "
                             "be in depth-first order")
        tabs = "\t" * len(stack)
        out.extend([f"{tabs}{'ROOT' if parent == -1 else 'JOINT'} {name}", f"{tabs}{{",
                    f"{tabs}\tOFFSET {_fmt(skeleton.offsets[j])}"])
        if skeleton.channels[j]:
            out.append(f"{tabs}\tCHANNELS {len(skeleton.channels[j])} {' '.join(skeleton.channels[j])}")
        stack.append(j)
    while stack:
        close()
    return out


def _fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.6f}" for v in values)
