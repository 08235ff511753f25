"""A hand bundle: one URDF/MJCF description plus the files it references, confined to one folder.

Uploads are hostile until proven otherwise (DESIGN.md section 8). :func:`open_bundle` takes a single
description or a .zip / .tar.gz / .tar, checks its size before reading it, unpacks archives member by
member (:mod:`unigrasp.hands.upload.archives`), finds the one description, passes it through the hardened XML
gate (:mod:`unigrasp.hands.upload.xml_safety`) and checks that every file it references resolves inside the
bundle. :meth:`Bundle.resolve` is the only way a reference becomes a path; nothing outside
``Bundle.root`` is ever read.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, NamedTuple

from lxml import etree

from unigrasp.errors import (
    HandFormatError,
    UnsafeBundleError,
    UnsupportedFormatError,
)
from unigrasp.hands.upload.archives import DRIVE_RE, Extractor, extract_tar, extract_zip
from unigrasp.hands.upload.limits import BundleLimits, check_upload_size
from unigrasp.hands.upload.xml_safety import (
    HandFormat,
    check_xml,
    detect_format,
    file_references,
    parse_xml,
    root_tag,
)

#: Deepest chain of MJCF ``<include>`` files followed.
MAX_INCLUDE_DEPTH = 8

#: References of these kinds may be missing (nothing we run reads them); they must still be confined.
OPTIONAL_KINDS = frozenset({"texture"})
#: MJCF compiler attributes naming folders, not files.
DIR_KINDS = frozenset({"meshdir", "assetdir", "texturedir"})

_SCHEME_RE = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]*):")
_DESCRIPTION_SUFFIXES = (".urdf", ".xml")


#: Maps a ROS-style package name to its folder (None when unknown).
PackageResolver = Callable[[str], "Path | None"]


def strip_path(ref: str) -> str:
    """MJCF ``strippath``: a file reference without its folders (``a/b\\c.stl`` -> ``c.stl``)."""
    return ref.replace("\\", "/").rsplit("/", 1)[-1]


class Reference(NamedTuple):
    """One file or folder a description names: its kind (``mesh``, ``include``, ``meshdir``, ...), the
    text as written, and where it resolves inside the bundle (``None`` for a missing optional file)."""

    kind: str
    ref: str
    path: Path | None


def _is_within(path: Path, root: Path) -> bool:
    return path == root or path.is_relative_to(root)


def _ref_parts(ref: str, folder: bool = False) -> tuple[bool, list[str]]:
    """Split a reference into ``(is_package, parts)``; refuse absolute paths, URIs, drives and NULs.
    A ``folder`` reference may name the base folder itself (MJCF ``meshdir="./"``: no parts).

    ``package://pkg/a/b.stl`` gives ``(True, ["pkg", "a", "b.stl"])``; ``meshes\\a.stl`` gives
    ``(False, ["meshes", "a.stl"])``. ``..`` is kept for relative paths (confined later) and refused in
    package paths.
    """
    if "\x00" in ref:
        raise UnsafeBundleError(f"Reference {ref!r} contains a NUL character; remove it.")
    if "$(" in ref:
        raise HandFormatError(
            f"Reference {ref!r} holds a xacro/roslaunch substitution; expand the description with xacro "
            "first."
        )
    is_package = ref.lower().startswith("package://")
    rest = ref[len("package://") :] if is_package else ref
    rest = rest.replace("\\", "/")
    if not is_package:
        if DRIVE_RE.match(rest):
            raise UnsafeBundleError(
                f"Reference {ref!r} is a Windows drive path; use a path relative to the description."
            )
        m = _SCHEME_RE.match(rest)
        if m:
            scheme = m.group(1).lower()
            hint = "local files" if scheme == "file" else "remote content"
            raise UnsafeBundleError(
                f"Reference {ref!r} is a {scheme}: URI; {hint} cannot be used. Put the file in the bundle "
                "and reference it by a relative path or package://."
            )
    if rest.startswith("/"):
        raise UnsafeBundleError(
            f"Reference {ref!r} is an absolute path; use a path relative to the description or package://."
        )
    parts = [p for p in rest.split("/") if p not in ("", ".")]
    if not parts and not (folder and rest.strip()):
        raise HandFormatError(f"Reference {ref!r} names no file.")
    if is_package and ".." in parts:
        raise UnsafeBundleError(f"Reference {ref!r} uses '..' inside a package path; remove it.")
    return is_package, parts


@dataclass
class Bundle:
    """A description and its files under ``root``; nothing outside ``root`` is ever read.

    ``text`` is the checked XML text of the description (it may differ from the file on disk when a
    caller fixed a vendor file in memory); ``filename`` is the name the user gave (or the file's).
    Bundles unpacked into a temporary folder own it: call :meth:`cleanup` or use ``with``.
    """

    root: Path
    description: Path
    text: str
    format: HandFormat
    filename: str
    limits: BundleLimits = field(default_factory=BundleLimits)
    owned_dir: Path | None = field(default=None, repr=False)
    #: package name -> its folder, for ``package://`` references not found in the bundle. Given by the
    #: CLI only (``--package-path``, installed packages); uploads to the service never have one, so they
    #: stay confined to their bundle.
    package_resolver: PackageResolver | None = field(default=None, repr=False)
    _names: dict[str, list[Path]] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.root = Path(self.root).resolve()
        self.description = Path(os.path.normpath(self.root / self.description))
        if not _is_within(self.description, self.root):
            raise UnsafeBundleError(f"The description {self.description} lies outside the bundle folder.")

    # -- life cycle ------------------------------------------------------------------------------------
    def cleanup(self) -> None:
        """Delete the temporary folder this bundle was unpacked into (no-op for folders it does not own)."""
        if self.owned_dir is not None:
            shutil.rmtree(self.owned_dir, ignore_errors=True)
            self.owned_dir = None

    def __enter__(self) -> Bundle:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.cleanup()

    # -- confinement -----------------------------------------------------------------------------------
    def confine(self, path: Path, ref: str | None = None) -> Path:
        """``path`` normalised (``..`` folded) if inside ``root``, else :class:`UnsafeBundleError`."""
        p = Path(os.path.normpath(self.root / path))
        if not _is_within(p, self.root):
            raise UnsafeBundleError(
                f"Reference {ref or str(path)!r} escapes the bundle folder; remove the '..'."
            )
        return p

    def resolve_dir(self, ref: str, base: Path | None = None) -> Path:
        """A folder reference (MJCF ``meshdir``, ...) confined to ``root``; the folder need not exist.
        ``./`` (or ``.``) is ``base`` itself."""
        is_package, parts = _ref_parts(ref, folder=True)
        start = (
            self.root if is_package else self.confine(base if base is not None else self.description.parent)
        )
        return self.confine(start.joinpath(*(parts[1:] if is_package else parts)), ref)

    def resolve(self, ref: str, base: Path | None = None) -> Path:
        """The file a mesh/include reference names, inside ``root``.

        ``package://pkg/rel`` tries ``root/rel``, ``root/pkg/rel`` and every shorter suffix of
        ``pkg/rel``; relative paths are relative to ``base`` (default: the description's folder);
        a bare name, or a package path not found, is then searched by its name anywhere under ``root``.
        Names match case-insensitively when no exact match exists (``.STL`` vs ``.stl``).

        Raises :class:`UnsafeBundleError` for absolute paths, URIs other than ``package://``, drive
        paths, ``..`` escaping ``root`` and symlinks leading out of it; :class:`HandFormatError` when
        the file is missing.
        """
        is_package, parts = _ref_parts(ref)
        if is_package:
            candidates = [self.root.joinpath(*parts[1:])] if len(parts) > 1 else []
            candidates += [self.root.joinpath(*parts[i:]) for i in range(len(parts)) if i != 1]
        else:
            start = self.confine(base if base is not None else self.description.parent)
            candidates = [self.confine(start.joinpath(*parts), ref)]
        for candidate in candidates:
            found = self._existing(candidate, ref)
            if found is not None:
                return found
        if is_package and self.package_resolver is not None and len(parts) > 1:
            found = self._in_package(parts, ref)
            if found is not None:
                return found
        if is_package or len(parts) == 1:
            found = self._by_name(parts[-1], ref)
            if found is not None:
                return found
        raise HandFormatError(
            f"The description references {ref!r}, which is not in the bundle; the bundle must contain it "
            "(upload a .zip or .tar.gz holding the description and its meshes)."
        )

    def _in_package(self, parts: list[str], ref: str) -> Path | None:
        """``package://pkg/rel`` in the folder the package resolver gives for ``pkg``, confined to it."""
        assert self.package_resolver is not None
        folder = self.package_resolver(parts[0])
        if folder is None:
            return None
        folder = Path(folder).resolve()
        path = folder.joinpath(*parts[1:])
        if not path.is_file():
            return None
        real = path.resolve()
        if not _is_within(real, folder):
            raise UnsafeBundleError(f"Reference {ref!r} is a symlink leading outside package {parts[0]!r}.")
        return real

    def _existing(self, candidate: Path, ref: str) -> Path | None:
        """``candidate`` (inside root) as an existing regular file, matching names case-insensitively."""
        rel = candidate.relative_to(self.root)
        p = self.root
        for part in rel.parts:
            nxt = p / part
            if not os.path.lexists(nxt):
                try:
                    matches = sorted(e for e in os.listdir(p) if e.casefold() == part.casefold())
                except OSError:
                    return None
                if not matches:
                    return None
                nxt = p / matches[0]
            p = nxt
        real = p.resolve()
        if not _is_within(real, self.root):
            raise UnsafeBundleError(f"Reference {ref!r} is a symlink leading outside the bundle; remove it.")
        if not real.is_file():
            if real.is_dir():
                raise HandFormatError(f"Reference {ref!r} names a folder, not a file.")
            return None
        return real

    def _by_name(self, name: str, ref: str) -> Path | None:
        """A file called ``name`` (case-insensitively) anywhere under root: the shallowest, then first."""
        if self._names is None:
            self._names = {}
            for dirpath, _dirs, files in os.walk(self.root):  # does not follow symlinked folders
                for f in files:
                    self._names.setdefault(f.casefold(), []).append(Path(dirpath) / f)
        hits = self._names.get(name.casefold(), [])
        exact = [h for h in hits if h.name == name] or hits
        for hit in sorted(exact, key=lambda h: (len(h.parts), str(h))):
            found = self._existing(hit, ref)
            if found is not None:
                return found
        return None

    # -- references ------------------------------------------------------------------------------------
    def references(self) -> list[Reference]:
        """Every file and folder the description (and, for MJCF, its includes) names, resolved.

        MJCF follows MuJoCo's rules: meshes, height fields and skins are under ``meshdir`` (else
        ``assetdir``), textures under ``texturedir`` (else ``assetdir``), includes and models relative to
        the main file's folder; with ``<compiler strippath="true">`` asset files lose their folders first.
        Included files pass :func:`check_xml` too. Raises like :meth:`resolve`.
        """
        if self.format == "urdf":
            return [self._reference(kind, ref, None) for kind, ref in file_references(self.text, "urdf")]
        docs = self._mjcf_documents()
        dirs: dict[str, str] = {}
        strip = False
        for _path, refs in docs:
            for kind, ref in refs:
                if kind in DIR_KINDS:
                    dirs[kind] = ref  # later compiler settings override earlier ones
                elif kind == "strippath":
                    strip = ref.lower() == "true"
        model_dir = self.description.parent
        out = [Reference(kind, ref, self.resolve_dir(ref, model_dir)) for kind, ref in dirs.items()]
        mesh_base = self._mjcf_dir(dirs, ("meshdir", "assetdir"))
        texture_base = self._mjcf_dir(dirs, ("texturedir", "assetdir"))
        for _path, refs in docs:
            for kind, ref in refs:
                if kind in DIR_KINDS or kind == "strippath":
                    continue
                if strip and kind in ("mesh", "hfield", "skin", "texture"):
                    ref = strip_path(ref)
                if kind in ("mesh", "hfield", "skin"):
                    base = mesh_base
                elif kind == "texture":
                    base = texture_base
                else:
                    base = model_dir
                out.append(self._reference(kind, ref, base))
        return out

    def _reference(self, kind: str, ref: str, base: Path | None) -> Reference:
        try:
            return Reference(kind, ref, self.resolve(ref, base))
        except HandFormatError:
            if kind in OPTIONAL_KINDS:
                _ref_parts(ref)  # unsafe references are refused even when optional
                return Reference(kind, ref, None)
            raise

    def _mjcf_dir(self, dirs: dict[str, str], order: tuple[str, ...]) -> Path:
        for kind in order:
            if kind in dirs:
                return self.resolve_dir(dirs[kind], self.description.parent)
        return self.description.parent

    def _mjcf_documents(self) -> list[tuple[Path, list[tuple[str, str]]]]:
        """The main MJCF text and every file it includes (recursively, each checked), with their refs."""
        docs: list[tuple[Path, list[tuple[str, str]]]] = []
        seen: set[Path] = set()

        def visit(path: Path, text: str, depth: int) -> None:
            if depth > MAX_INCLUDE_DEPTH:
                raise HandFormatError(f"MJCF includes nest deeper than {MAX_INCLUDE_DEPTH} levels.")
            seen.add(path)
            refs = file_references(text, "mjcf")
            docs.append((path, refs))
            for kind, ref in refs:
                if kind != "include":
                    continue
                inc = self.resolve(ref, self.description.parent)
                if inc in seen:
                    continue
                inc_text = check_xml(inc.read_bytes(), what=f"included file {ref!r}")
                visit(inc, inc_text, depth + 1)

        visit(self.description, self.text, 0)
        return docs

    # -- constructors ----------------------------------------------------------------------------------
    @classmethod
    def from_directory(
        cls,
        root: Path,
        description: Path | str,
        text: str | None = None,
        limits: BundleLimits | None = None,
    ) -> Bundle:
        """A bundle over trusted installed files (the catalog of real hands), with the same confinement.

        ``description`` is relative to ``root`` (or absolute inside it); ``text``, when given, replaces
        the file's content (in-memory fixes of vendor files) and still passes :func:`check_xml`.
        """
        root = Path(root).resolve()
        desc = Path(description)
        desc = Path(os.path.normpath(desc if desc.is_absolute() else root / desc))
        if not _is_within(desc, root):
            raise UnsafeBundleError(f"The description {description} lies outside {root}.")
        if text is None:
            if not desc.is_file():
                raise HandFormatError(f"No description file at {desc}.")
            checked = check_xml(desc.read_bytes(), what=_what(desc.name))
        else:
            checked = check_xml(text, what=_what(desc.name))
        fmt = detect_format(parse_xml(checked, what=_what(desc.name)), what=_what(desc.name))
        bundle = cls(root, desc, checked, fmt, desc.name, limits or BundleLimits())
        bundle.references()
        return bundle


# -- opening uploads ---------------------------------------------------------------------------------


def _what(name: str) -> str:
    """How messages name a description file."""
    return f"description {name!r}" if name else "hand description"


def _kind_of(name: str, head: bytes) -> str:
    """``"xml"``, ``"zip"``, ``"tgz"`` or ``"tar"`` from the file name, else sniffed from the first bytes."""
    lower = name.lower()
    if lower.endswith(_DESCRIPTION_SUFFIXES):
        return "xml"
    if lower.endswith(".zip"):
        return "zip"
    if lower.endswith((".tar.gz", ".tgz")):
        return "tgz"
    if lower.endswith(".tar"):
        return "tar"
    suffix = Path(lower).suffix
    if suffix and not suffix[1:].isdigit():
        hint = " Expand it with xacro first." if suffix == ".xacro" else ""
        raise UnsupportedFormatError(
            f"{name!r}: {suffix} files are not read. Upload a .urdf or MJCF .xml file, or a .zip / .tar.gz "
            f"holding one such file and its meshes.{hint}"
        )
    if head.startswith(b"PK\x03\x04"):
        return "zip"
    if head.startswith(b"\x1f\x8b"):
        return "tgz"
    if head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<"):
        return "xml"
    raise UnsupportedFormatError(
        f"Cannot tell what {name or 'the upload'!r} is; upload a .urdf, MJCF .xml, .zip or .tar.gz file."
    )


def _safe_filename(name: str, default: str) -> str:
    """The last component of a user-given file name, reduced to harmless characters."""
    base = name.replace("\\", "/").rsplit("/", 1)[-1]
    base = re.sub(r"[^A-Za-z0-9._+\-]", "_", base).lstrip(".")
    return base[:200] or default


def _xml_root_tag(path: Path) -> str | None:
    """The root tag of an XML file, read with the hardened settings and stopping at the first element."""
    try:
        for _event, el in etree.iterparse(
            str(path),
            events=("start",),
            resolve_entities=False,
            no_network=True,
            load_dtd=False,
            huge_tree=False,
        ):
            return root_tag(el)
    except (etree.XMLSyntaxError, OSError, ValueError):
        return None
    return None


def _walk_files(dest: Path) -> Iterator[Path]:
    for dirpath, _dirs, files in os.walk(dest):
        for f in sorted(files):
            yield Path(dirpath) / f


def _find_description(dest: Path) -> Path:
    """The one description among unpacked files: ``.urdf`` files and top-level ``<mujoco>`` ``.xml`` files."""
    files = sorted(_walk_files(dest))
    urdfs = [f for f in files if f.name.lower().endswith(".urdf")]
    mjcfs = [f for f in files if f.name.lower().endswith(".xml") and _xml_root_tag(f) == "mujoco"]
    if len(mjcfs) > 1:  # drop files that another MJCF file includes
        included: set[Path] = set()
        for f in mjcfs:
            text = check_xml(f.read_bytes(), what=_what(f.name))
            for kind, ref in file_references(text, "mjcf"):
                if kind == "include":
                    _pkg, parts = _ref_parts(ref)
                    included.add(Path(os.path.normpath(f.parent.joinpath(*parts))))
        mjcfs = [f for f in mjcfs if f not in included]
    found = urdfs + mjcfs
    rel = [str(f.relative_to(dest)) for f in found]
    if len(found) == 1:
        return found[0]
    if not found:
        names = [str(f.relative_to(dest)) for f in files[:10]]
        more = f" and {len(files) - 10} more" if len(files) > 10 else ""
        held = ", ".join(names) + more if names else "nothing"
        raise HandFormatError(
            "The archive holds no hand description (a .urdf file, or an MJCF .xml with a <mujoco> root); "
            f"it holds {held}."
        )
    raise HandFormatError(
        f"The archive holds {len(found)} hand descriptions ({', '.join(rel)}); it must hold exactly one."
    )


def open_bundle(
    source: Path | bytes,
    filename: str | None = None,
    *,
    limits: BundleLimits | None = None,
    workdir: Path | None = None,
    package_resolver: PackageResolver | None = None,
) -> Bundle:
    """Open an upload: a .urdf/.xml description, a .zip, a .tar.gz/.tgz or a .tar, as a path or bytes.

    A description path may be relative to the working directory. ``package_resolver`` (the CLI's, never
    the service's) finds ``package://pkg/...`` references that the bundle does not hold.

    ``filename`` names the type of raw bytes (and overrides a path's name). The size is checked before
    anything is read. Archives (and descriptions given as bytes) go into a new folder under ``workdir``
    (default: the system temp folder), owned by the returned bundle: call :meth:`Bundle.cleanup`.

    Raises :class:`BundleLimitError` (413) for sizes and counts, :class:`UnsafeBundleError` for hostile
    content, :class:`UnsupportedFormatError` (415) for unknown types, :class:`HandFormatError` otherwise.
    """
    limits = limits if limits is not None else BundleLimits()
    if isinstance(source, bytes | bytearray | memoryview):
        return _open_bytes(bytes(source), filename or "", limits, workdir)
    path = Path(os.path.abspath(source))  # relative to the working directory, symlinks kept
    try:
        st = path.stat()
    except OSError:
        raise HandFormatError(f"No file at {path}.") from None
    if not stat.S_ISREG(st.st_mode):
        raise UnsupportedFormatError(f"{path} is not a regular file.")
    check_upload_size(st.st_size, limits)
    with path.open("rb") as fh:
        kind = _kind_of(filename or path.name, fh.read(8))
        if kind != "xml":
            fh.seek(0)
            return _open_archive(fh, kind, st.st_size, filename or path.name, limits, workdir,
                                 package_resolver)
    # A description on disk: its folder is the bundle; nothing is copied. The description is named
    # relative to that folder (a relative or symlinked folder must not be applied twice).
    text = check_xml(path.read_bytes(), what=_what(path.name))
    fmt = detect_format(parse_xml(text, what=_what(path.name)), what=_what(path.name))
    bundle = Bundle(path.parent, Path(path.name), text, fmt, filename or path.name, limits,
                    package_resolver=package_resolver)
    bundle.references()
    return bundle


def _new_dest(workdir: Path | None) -> Path:
    if workdir is not None:
        Path(workdir).mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix="unigrasp-bundle-", dir=workdir)).resolve()


def _open_bytes(data: bytes, name: str, limits: BundleLimits, workdir: Path | None) -> Bundle:
    check_upload_size(len(data), limits)
    kind = _kind_of(name, data[:8])
    if kind != "xml":
        return _open_archive(io.BytesIO(data), kind, len(data), name, limits, workdir)
    text = check_xml(data, what=_what(name))
    fmt = detect_format(parse_xml(text, what=_what(name)))
    dest = _new_dest(workdir)
    try:
        desc = dest / _safe_filename(name, "hand.urdf" if fmt == "urdf" else "hand.xml")
        if not desc.name.lower().endswith(_DESCRIPTION_SUFFIXES):
            desc = desc.with_name(desc.name + (".urdf" if fmt == "urdf" else ".xml"))
        desc.write_text(text, encoding="utf-8")
        bundle = Bundle(dest, desc, text, fmt, name or desc.name, limits, owned_dir=dest)
        bundle.references()
        return bundle
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise


def _open_archive(
    fh: IO[bytes], kind: str, size: int, name: str, limits: BundleLimits, workdir: Path | None,
    package_resolver: PackageResolver | None = None,
) -> Bundle:
    """Unpack an archive stream into a new folder, find its description, check every reference."""
    dest = _new_dest(workdir)
    try:
        ex = Extractor(dest, limits, size)
        if kind == "zip":
            extract_zip(fh, ex)
        else:
            extract_tar(fh, ex)
        desc = _find_description(dest)
        text = check_xml(desc.read_bytes(), what=_what(desc.name))
        fmt = detect_format(parse_xml(text, what=_what(desc.name)), what=_what(desc.name))
        bundle = Bundle(dest, desc, text, fmt, name or desc.name, limits, owned_dir=dest,
                        package_resolver=package_resolver)
        bundle.references()
        return bundle
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise
