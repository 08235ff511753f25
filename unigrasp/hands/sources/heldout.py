"""Real hands kept out of every choice: the "any hand" check beyond the catalog.

The catalog's hands (:mod:`.catalog`) come with options someone chose for them (root links, finger names,
couplings, contact frames) and are what the networks train and are chosen on. The hands here are loaded
the way a user's upload is: the vendor file as it is installed, no :class:`HandOptions` beyond a name and,
for a hand cut out of a whole robot, its root link, so the fingers, pads and limits are whatever the loader
finds. No training config, tuning run or threshold
may use them; they appear only as held-out (U) rows of test builds (``training/data/configs``) and in the
benchmarks that report on them.

* ``inspire-hand``: robosuite's Inspire right hand (5 fingers, 12 joints). The file has one position
  actuator per joint and no equality constraints (robosuite's controller copies 6 commands onto the 12
  joints in Python), so as uploaded it is a 12-DoF hand.
* ``fourier-hand``: robosuite's Fourier GR1 right hand (5 fingers, 11 joints, the same arrangement).
* ``psyonic-hand``: the PSYONIC Ability right hand of example-robot-data's Alex humanoid (5 fingers, 6
  independent joints, the four fingers' distal joints mimic their proximal ones), cut out of the robot at
  its hand's base link: the one option someone cutting a hand out of a robot description has to give.
* ``g1-dex3-hand``: the Dex3-1 right hand of example-robot-data's Unitree G1 (3 fingers, 7 joints), cut at
  its palm link likewise.
* ``tiago-hand``: the Hey5 hand of example-robot-data's TIAGo (5 fingers; added in session 27, after the
  others' results, and looked at only as a loader check). The URDF has no mimic tags (Gazebo couples the
  joints), so as uploaded every one of the fingers' 33 joints is its own, and each of its three motors is a
  joint moving a 1 mm sphere: markers, which the loader does not take for fingers.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from unigrasp.hands.model.export import zip_files
from unigrasp.hands.model.hand import Hand
from unigrasp.hands.model.loader import load_hand
from unigrasp.hands.model.options import HandOptions
from unigrasp.hands.sources.catalog import INSTALL_HINT, MissingPackageError, example_robot_data, robosuite_grippers
from unigrasp.hands.upload.bundle import Bundle


@dataclass(frozen=True)
class HeldOutHand:
    """A vendor file loaded with default options."""

    name: str
    fingers: int  #: what the loader finds (checked by the tests)
    package: str  #: "robosuite" (under its ``models/assets/grippers``) or "example-robot-data" (under its share)
    file: str
    description: str
    root_link: str | None = None  #: where a hand is cut out of a whole robot's description


HELD_OUT_HANDS: dict[str, HeldOutHand] = {
    h.name: h
    for h in (
        HeldOutHand("inspire-hand", 5, "robosuite", "inspire_right_hand.xml",
                    "Inspire right hand, 5 fingers, 12 joints, the file as installed"),
        HeldOutHand("fourier-hand", 5, "robosuite", "fourier_right_hand.xml",
                    "Fourier GR1 right hand, 5 fingers, 11 joints, the file as installed"),
        HeldOutHand("psyonic-hand", 5, "example-robot-data", "robots/alex_description/urdf/alex_psyonic_hands.urdf",
                    "PSYONIC Ability right hand of the Alex humanoid, 5 fingers, 6 joints (4 coupled pairs)",
                    root_link="RightPsyonicAbilityBaseLink"),
        HeldOutHand("g1-dex3-hand", 3, "example-robot-data",
                    "robots/g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
                    "Unitree Dex3-1 right hand of the G1 humanoid, 3 fingers, 7 joints",
                    root_link="right_hand_palm_link"),
        HeldOutHand("tiago-hand", 5, "example-robot-data", "robots/tiago_description/robots/tiago.urdf",
                    "PAL Hey5 hand of the TIAGo robot, 5 fingers, 36 joints (33 in the fingers)",
                    root_link="hand_palm_link"),
    )
}


def _folder(entry: HeldOutHand) -> Path:
    if entry.package == "robosuite":
        return robosuite_grippers(entry.name)
    return example_robot_data(entry.name)


@functools.cache
def held_out_bundle(name: str) -> Bundle:
    """The installed file of held-out hand ``name`` as an upload bundle (confined to its package folder)."""
    if name not in HELD_OUT_HANDS:
        raise KeyError(f"no held-out hand {name!r}; there are {', '.join(HELD_OUT_HANDS)}")
    entry = HELD_OUT_HANDS[name]
    folder = _folder(entry)
    if not (folder / entry.file).is_file():
        raise MissingPackageError(f"the held-out hand {name!r} is read from {entry.package}'s {entry.file}, "
                                  f"which is not installed; install the data extra: {INSTALL_HINT}")
    return Bundle.from_directory(folder, entry.file)


@functools.cache
def load_held_out_hand(name: str) -> Hand:
    """Held-out hand ``name`` with default options (its name and, cut out of a robot, its root link), loaded
    once per process."""
    return load_hand(held_out_bundle(name), held_out_options(name))


def held_out_options(name: str) -> HandOptions:
    """The options held-out hand ``name`` loads with: nothing chosen for the hand but where to cut it."""
    return HandOptions(name=name, root_link=HELD_OUT_HANDS[name].root_link)


def held_out_zip(name: str) -> bytes:
    """The vendor's files as a user would upload them: a .zip of the installed description and every file it
    references, at their paths relative to the package folder (:func:`zip_files`: the same bytes each time)."""
    bundle = held_out_bundle(name)
    files = {bundle.description} | {r.path for r in bundle.references() if r.path is not None and r.path.is_file()}
    return zip_files({str(path.relative_to(bundle.root)): path.read_bytes() for path in sorted(files)})
