"""Archive extraction with every check done before or while a byte is written.

Members are written one by one under a fresh folder: no absolute paths, drives, ``..`` or NULs in
names, no links, devices or sparse files, each path once, a bounded member count, bytes counted as
they are written (not as headers declare) against the unpacked-size cap, and a bounded compression
ratio per member and for the whole archive. Tar archives are read as a stream, so a bomb stops at the
cap without being listed first.
"""

from __future__ import annotations

import os
import re
import stat
import tarfile
import zipfile
import zlib
from pathlib import Path
from typing import IO, Protocol

from unigrasp.errors import BundleLimitError, HandFormatError, UnsafeBundleError
from unigrasp.hands.upload.limits import BundleLimits, MiB

#: Members (and archives) smaller than this are not ratio-checked: tiny text files compress very well.
RATIO_MIN_BYTES = 1 * MiB
#: Copy buffer for extraction.
CHUNK = 64 * 1024
#: A Windows drive at the start of a path.
DRIVE_RE = re.compile(r"^[A-Za-z]:")


def _member_parts(name: str) -> list[str]:
    """The path components of an archive member; refuse absolute paths, drives, ``..`` and NULs."""
    if "\x00" in name:
        raise UnsafeBundleError(f"Archive member {name!r} has a NUL character in its name.")
    norm = name.replace("\\", "/")
    if norm.startswith("/") or DRIVE_RE.match(norm):
        raise UnsafeBundleError(f"Archive member {name!r} has an absolute path; archive relative paths only.")
    parts = [p for p in norm.split("/") if p not in ("", ".")]
    if ".." in parts:
        raise UnsafeBundleError(
            f"Archive member {name!r} contains '..'; it would be written outside the bundle."
        )
    return parts


def _bomb(what: str, limits: BundleLimits) -> UnsafeBundleError:
    return UnsafeBundleError(
        f"{what} expands more than {limits.max_ratio:g}x (compression ratio); compression bombs are refused."
    )


class Readable(Protocol):
    """Anything with ``read(n) -> bytes`` (an archive member stream)."""

    def read(self, size: int = ..., /) -> bytes: ...


def copy_capped(
    src: Readable,
    out: IO[bytes],
    *,
    name: str,
    declared: int,
    compressed: int | None,
    budget: int,
    limits: BundleLimits,
    before: int = 0,
    archive_bytes: int | None = None,
) -> int:
    """Copy ``src`` to ``out`` in chunks, counting the bytes actually written; return that count.

    Aborts with :class:`BundleLimitError` once more than ``budget`` bytes (what is left of
    ``max_unpacked_bytes``) are written, and with :class:`UnsafeBundleError` when the member outgrows
    its declared size or, past :data:`RATIO_MIN_BYTES`, its compression ratio exceeds ``max_ratio``
    (``compressed``: the member's compressed size; ``archive_bytes``: the whole archive's, with
    ``before`` bytes already unpacked from it).
    """
    n = 0
    while True:
        chunk = src.read(CHUNK)
        if not chunk:
            return n
        n += len(chunk)
        if n > budget:
            raise BundleLimitError(
                f"The archive unpacks to more than {limits.max_unpacked_bytes // MiB} MiB "
                f"(at member {name!r}); make it smaller."
            )
        if n > declared:
            raise UnsafeBundleError(
                f"Archive member {name!r} is larger than its header says ({declared} bytes)."
            )
        if compressed is not None and n > RATIO_MIN_BYTES and n > limits.max_ratio * max(compressed, 1):
            raise _bomb(f"Archive member {name!r}", limits)
        total = before + n
        if (
            archive_bytes is not None
            and total > RATIO_MIN_BYTES
            and total > limits.max_ratio * max(archive_bytes, 1)
        ):
            raise _bomb("The archive", limits)
        out.write(chunk)


class Extractor:
    """Writes archive members under ``dest`` with every check of the module docstring."""

    def __init__(self, dest: Path, limits: BundleLimits, archive_bytes: int) -> None:
        self.dest = dest
        self.limits = limits
        self.archive_bytes = archive_bytes
        self.members = 0
        self.declared = 0
        self.written = 0

    def count(self, name: str, declared: int) -> None:
        self.members += 1
        if self.members > self.limits.max_files:
            raise BundleLimitError(
                f"The archive holds more than {self.limits.max_files} members; pack only the description and "
                "its meshes."
            )
        self.declared += max(declared, 0)
        if self.declared > self.limits.max_unpacked_bytes:
            raise BundleLimitError(
                f"The archive declares more than {self.limits.max_unpacked_bytes // MiB} MiB unpacked "
                f"(at member {name!r}); make it smaller."
            )

    def target(self, name: str) -> Path | None:
        """Where a member goes, or ``None`` for members skipped (the archive root, macOS metadata)."""
        parts = _member_parts(name)
        if not parts or parts[0] == "__MACOSX" or parts[-1].startswith("._"):
            return None
        target = Path(os.path.normpath(self.dest.joinpath(*parts)))
        if not target.is_relative_to(self.dest):
            raise UnsafeBundleError(f"Archive member {name!r} would be written outside the bundle.")
        return target

    def mkdir(self, target: Path, name: str) -> None:
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise HandFormatError(f"Archive member {name!r} cannot be unpacked: {e.strerror}.") from None

    def write(self, target: Path, src: IO[bytes], name: str, declared: int, compressed: int | None) -> None:
        self.mkdir(target.parent, name)
        try:
            fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        except FileExistsError:
            raise UnsafeBundleError(
                f"Archive member {name!r} appears twice; each path may appear once."
            ) from None
        except OSError as e:
            raise HandFormatError(f"Archive member {name!r} cannot be unpacked: {e.strerror}.") from None
        with os.fdopen(fd, "wb") as out:
            self.written += copy_capped(
                src,
                out,
                name=name,
                declared=declared,
                compressed=compressed,
                budget=self.limits.max_unpacked_bytes - self.written,
                limits=self.limits,
                before=self.written,
                archive_bytes=self.archive_bytes,
            )
        self.check_total_ratio(self.written)

    def check_total_ratio(self, total: int) -> None:
        if total > RATIO_MIN_BYTES and total > self.limits.max_ratio * max(self.archive_bytes, 1):
            raise _bomb("The archive", self.limits)


def extract_zip(fileobj: IO[bytes], ex: Extractor) -> None:
    try:
        zf = zipfile.ZipFile(fileobj)
    except (zipfile.BadZipFile, OSError, EOFError):
        raise HandFormatError("The .zip file is damaged or not a zip archive.") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > ex.limits.max_files:
            raise BundleLimitError(
                f"The archive holds {len(infos)} members, more than {ex.limits.max_files}; pack only the "
                "description and its meshes."
            )
        for info in infos:  # every check before the first byte is written
            mode = info.external_attr >> 16
            ftype = stat.S_IFMT(mode)
            if stat.S_ISLNK(mode):
                raise UnsafeBundleError(f"Archive member {info.filename!r} is a symlink; links are refused.")
            if ftype and ftype not in (stat.S_IFREG, stat.S_IFDIR):
                raise UnsafeBundleError(f"Archive member {info.filename!r} is not a regular file or folder.")
            if info.flag_bits & 0x1:
                raise HandFormatError(
                    f"Archive member {info.filename!r} is encrypted; upload it unencrypted."
                )
            ex.target(info.filename)
            ex.count(info.filename, info.file_size)
            if info.file_size > RATIO_MIN_BYTES and info.file_size > ex.limits.max_ratio * max(
                info.compress_size, 1
            ):
                raise _bomb(f"Archive member {info.filename!r}", ex.limits)
        ex.check_total_ratio(ex.declared)
        for info in infos:
            target = ex.target(info.filename)
            if target is None:
                continue
            if info.is_dir():
                ex.mkdir(target, info.filename)
                continue
            try:
                with zf.open(info) as src:
                    ex.write(target, src, info.filename, info.file_size, info.compress_size)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as e:
                raise HandFormatError(f"Archive member {info.filename!r} cannot be read: {e}.") from None


def extract_tar(fileobj: IO[bytes], ex: Extractor) -> None:
    # Stream mode: members are checked and written one by one, so a bomb is stopped at the cap
    # without first decompressing the whole archive to list it.
    try:
        with tarfile.open(fileobj=fileobj, mode="r|*") as tf:
            for member in tf:
                name = member.name
                target = ex.target(name)
                if member.issym() or member.islnk():
                    raise UnsafeBundleError(f"Archive member {name!r} is a link; links are refused.")
                if not (member.isreg() or member.isdir()):
                    raise UnsafeBundleError(f"Archive member {name!r} is not a regular file or folder.")
                if member.issparse():
                    raise UnsafeBundleError(
                        f"Archive member {name!r} is a sparse file; sparse files are refused."
                    )
                ex.count(name, member.size)
                if target is None:
                    continue
                if member.isdir():
                    ex.mkdir(target, name)
                    continue
                src = tf.extractfile(member)
                if src is None:
                    raise HandFormatError(f"Archive member {name!r} cannot be read.")
                with src:
                    ex.write(target, src, name, member.size, None)
    except (tarfile.TarError, EOFError, zlib.error, OSError) as e:
        raise HandFormatError(f"The archive is damaged or not a tar archive: {e}.") from None
