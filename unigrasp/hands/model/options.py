"""What a user may say about a hand (API.md ``options``) and the catalog's extra edits."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from unigrasp.errors import HandFormatError


@dataclass(frozen=True)
class ContactFrameSpec:
    """A user-given contact frame on a tip link: point and outward pad normal, in the link frame."""

    offset: tuple[float, float, float]
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class HandOptions:
    """What the user may say about a hand (API.md ``options``), plus catalog-only edits."""

    name: str | None = None
    fingers: tuple[str, ...] | None = None
    finger_names: tuple[str, ...] | None = None
    root_link: str | None = None
    contact_frames: Mapping[str, ContactFrameSpec] = field(default_factory=dict)
    couplings: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    drop_links: tuple[str, ...] = ()
    lock_joints: Mapping[str, float] = field(default_factory=dict)


def options_from_api(obj: Mapping[str, object]) -> HandOptions:
    """HandOptions from API.md ``options`` JSON: ``{"name", "fingers", "root_link", "contact_frames"}``.

    Raises HandFormatError naming the field that is wrong; unknown keys are refused.
    """
    known = {"name", "fingers", "root_link", "contact_frames"}
    extra = sorted(set(obj) - known)
    if extra:
        raise HandFormatError(f"options has unknown keys {extra}; known keys are {sorted(known)}")
    name, fingers, root_link = obj.get("name"), obj.get("fingers"), obj.get("root_link")
    if name is not None and not isinstance(name, str):
        raise HandFormatError("options.name must be a string")
    if root_link is not None and not isinstance(root_link, str):
        raise HandFormatError("options.root_link must be a link name")
    if fingers is not None and (not isinstance(fingers, list | tuple) or not all(isinstance(f, str) for f in fingers)):
        raise HandFormatError("options.fingers must be a list of tip link names")
    raw = obj.get("contact_frames") or {}
    if not isinstance(raw, Mapping):
        raise HandFormatError("options.contact_frames must map a tip link to {offset, normal}")
    frames = {}
    for link, spec in raw.items():
        try:
            offset = tuple(float(v) for v in spec["offset"])
            normal = tuple(float(v) for v in spec["normal"])
        except (KeyError, TypeError, ValueError):
            raise HandFormatError(f"options.contact_frames[{link!r}] must be {{offset: [x, y, z], "
                                  "normal: [x, y, z]}") from None
        if len(offset) != 3 or len(normal) != 3:
            raise HandFormatError(f"options.contact_frames[{link!r}]: offset and normal take 3 numbers each")
        frames[str(link)] = ContactFrameSpec((offset[0], offset[1], offset[2]), (normal[0], normal[1], normal[2]))
    return HandOptions(name=name, fingers=tuple(fingers) if fingers else None, root_link=root_link,
                       contact_frames=frames)
