"""Typed errors of the domain core.

The service maps these to HTTP problems in exactly one place (400, 413, 415). Each message tells
the user what to fix. Every error the core raises on bad input derives from :class:`UniGraspError`.
"""

from __future__ import annotations


class UniGraspError(ValueError):
    """Base of every error caused by bad input to the core."""

    #: The HTTP status this error maps to.
    http_status = 400


class HandFormatError(UniGraspError):
    """The hand description is malformed: bad XML, unknown joint, missing mesh, no fingers, ..."""


class UnsafeBundleError(UniGraspError):
    """The upload is hostile or unsafe: DOCTYPE/entities, path escapes, links, archive bombs."""


class BundleLimitError(UniGraspError):
    """The upload or archive exceeds a size or count limit."""

    http_status = 413


class MeshLimitError(UniGraspError):
    """A mesh exceeds the vertex or face limit, or cannot be read."""

    http_status = 413


class UnsupportedFormatError(UniGraspError):
    """The file type is not one we read (neither URDF, MJCF, .zip nor .tar.gz)."""

    http_status = 415


class CloudFormatError(UniGraspError):
    """A point cloud is malformed: wrong shape, NaN, empty, unreadable file."""
