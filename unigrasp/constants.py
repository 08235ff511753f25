"""One definition of each fact the whole project shares (STYLE.md: "one definition of each fact").

Units are metres and radians everywhere. Points of a hand are in its root link frame.
"""

from __future__ import annotations

#: Points per hand surface cloud and per object cloud (the paper's L).
N_POINTS = 2048

#: Contact tolerance of the paper: every fingertip within 5 mm of its contact point.
CONTACT_TOL_M = 0.005

#: Tip normal against surface normal: within 30 degrees.
NORMAL_TOL_DEG = 30.0

#: Friction coefficients of the paper: 0.5 for two contacts, 0.65 for three or more.
MU_TWO_FINGERS = 0.5
MU_MULTI_FINGERS = 0.65

#: Friction cones are approximated by pyramids with this many sides.
CONE_EDGES = 16

#: Force-closure quality threshold (the paper's).
FC_QUALITY_MIN = 1e-4

#: A hand has at most this many boundary configurations (plus the central one).
MAX_BOUNDARY_CONFIGS = 64

#: At most this many contact fingers.
MAX_FINGERS = 5

#: Continuous joints are treated as having these limits.
CONTINUOUS_LIMITS = (-3.141592653589793, 3.141592653589793)

#: Seed for every "fixed, seeded" choice that is part of a hand's identity (corner sampling, surface sampling).
HAND_SEED = 0

#: A cloud sent to the service or read from a file has between this many and MAX_CLOUD_POINTS points.
MIN_CLOUD_POINTS = 64
MAX_CLOUD_POINTS = 20000

#: Estimated normals: PCA of this many nearest neighbours (the paper's baseline).
NORMAL_K = 30

#: Rendered points lower than this above the table (z = 0) are table points and are dropped.
TABLE_EPS_M = 0.001

#: Longest side of the 5 instances of every object (metres), smallest first.
OBJECT_SCALES_M = (0.05, 0.10, 0.15, 0.20, 0.25)

#: Seed for every "fixed, seeded" choice that is part of an object's identity (procedural shapes, rest pose,
#: the train/test split, render viewpoints).
OBJECT_SEED = 0
