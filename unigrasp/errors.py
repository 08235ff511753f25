"""Typed errors of the domain core.

Each message tells the user what to fix. Every error the core raises on bad input derives from
:class:`UniGraspError`. The core knows nothing of HTTP: the service maps these classes to status
codes in exactly one place (``service/errors.py``).
"""

from __future__ import annotations


class UniGraspError(ValueError):
    """Base of every error caused by bad input to the core."""


class HandFormatError(UniGraspError):
    """The hand description is malformed: bad XML, unknown joint, missing mesh, no fingers, ..."""


class UnsafeBundleError(UniGraspError):
    """The upload is hostile or unsafe: DOCTYPE/entities, path escapes, links, archive bombs."""


class BundleLimitError(UniGraspError):
    """The upload or archive exceeds a size or count limit."""


class MeshLimitError(UniGraspError):
    """A mesh exceeds the vertex or face limit, or cannot be read."""


class UnsupportedFormatError(UniGraspError):
    """The file type is not one we read (neither URDF, MJCF, .zip nor .tar.gz), or needs an extra not installed."""


class CloudFormatError(UniGraspError):
    """A point cloud is malformed: wrong shape, NaN, empty, unreadable file."""


class ImplausibleCloudError(UniGraspError):
    """A well-formed cloud that cannot be an object in metres (e.g. 2 m across: millimetres, probably)."""


class MethodUnavailableError(UniGraspError):
    """The requested grasp method has no model in this deployment (e.g. ``pssn`` before models ship)."""
