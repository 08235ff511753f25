"""The hardened XML gate every hand description passes before any other parser sees it.

Uploads are hostile until proven otherwise (DESIGN.md section 8). A URDF or MJCF file needs neither a
DTD nor entities, so their mere presence is refused *before* parsing, by a plain scan of the text:
no DOCTYPE (which covers internal entity bombs and external DTDs), no ENTITY declarations, no XInclude,
no stylesheet/model processing instructions. Only then does lxml parse it, with a parser that resolves
no entities, loads no DTD, touches no network and refuses huge trees.

Downstream parsers (pinocchio's urdfdom and property_tree, MuJoCo's tinyxml2, yourdfpy) read only text
that has passed :func:`check_xml`.
"""

from __future__ import annotations

import re
from typing import Literal

from lxml import etree

from unigrasp.errors import HandFormatError, UnsafeBundleError

HandFormat = Literal["urdf", "mjcf"]

#: Markup that declares or pulls in a DTD or entities; none of it belongs in a hand description.
_DTD_RE = re.compile(rb"<!\s*(DOCTYPE|ENTITY|ELEMENT|ATTLIST|NOTATION)", re.IGNORECASE)
#: Instructions some processors follow to fetch external content.
_EXTERNAL_PI_RE = re.compile(rb"<\?\s*(xml-stylesheet|xml-model)\b", re.IGNORECASE)
_XINCLUDE_RE = re.compile(rb"http://www\.w3\.org/(2001|2003)/XInclude", re.IGNORECASE)

#: MJCF elements whose attributes name files: tag -> attributes.
MJCF_FILE_ATTRS: dict[str, tuple[str, ...]] = {
    "mesh": ("file",),
    "texture": ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"),
    "hfield": ("file",),
    "skin": ("file",),
    "include": ("file",),
    "model": ("file",),
}
#: MJCF ``<compiler>`` attributes naming asset folders.
MJCF_DIR_ATTRS = ("meshdir", "assetdir", "texturedir")


def decode_xml(data: bytes | str, *, what: str = "hand description") -> str:
    """Decode raw bytes as UTF-8 (a UTF-8 BOM is dropped; UTF-16 with a BOM is accepted too).

    Raises :class:`HandFormatError` when the bytes are not text in one of those encodings.
    """
    if isinstance(data, str):
        return data[1:] if data.startswith("\ufeff") else data
    try:
        if data.startswith((b"\xff\xfe", b"\xfe\xff")):
            return data.decode("utf-16")
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise HandFormatError(
            f"The {what} is not UTF-8 text (byte {e.start} cannot be decoded); save it as UTF-8."
        ) from None


def refuse_dtd(text: str | bytes, *, what: str = "hand description") -> None:
    """Refuse DOCTYPE, ENTITY and other DTD markup, XInclude and external-content instructions.

    A plain scan of the text, done before any parser sees it. Conservative: the markup is refused even
    inside comments or CDATA. Raises :class:`UnsafeBundleError` saying what to remove.
    """
    raw = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    m = _DTD_RE.search(raw)
    if m is not None:
        kind = m.group(1).decode().upper()
        line = raw.count(b"\n", 0, m.start()) + 1
        raise UnsafeBundleError(
            f"The {what} contains a <!{kind} ...> declaration (line {line}). DTDs and entities are not "
            f"allowed in uploads; remove the <!{kind}> and any &entity; references."
        )
    m = _EXTERNAL_PI_RE.search(raw)
    if m is not None:
        line = raw.count(b"\n", 0, m.start()) + 1
        raise UnsafeBundleError(
            f"The {what} contains a <?{m.group(1).decode()} ...?> instruction (line {line}) that could pull "
            "in external content; remove it."
        )
    m = _XINCLUDE_RE.search(raw)
    if m is not None:
        line = raw.count(b"\n", 0, m.start()) + 1
        raise UnsafeBundleError(
            f"The {what} uses XInclude (line {line}), which could pull in external content; remove it."
        )


def _parser() -> etree.XMLParser:
    """A fresh hardened lxml parser (lxml parsers must not be shared across threads)."""
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        encoding="utf-8",
    )


def parse_xml(text: str, *, what: str = "hand description") -> etree._Element:
    """Parse checked XML text with the hardened parser and return its root element.

    Runs :func:`refuse_dtd` first, so it is safe on unchecked text too. Raises
    :class:`HandFormatError` with the line number when the text is not well-formed XML.
    """
    refuse_dtd(text, what=what)
    if not text.strip():
        raise HandFormatError(f"The {what} is empty.")
    try:
        root = etree.fromstring(text.encode("utf-8"), parser=_parser())
    except etree.XMLSyntaxError as e:
        line = e.lineno if e.lineno is not None else "?"
        msg = str(e.msg).strip() if e.msg else str(e)
        raise HandFormatError(f"The {what} is not well-formed XML (line {line}): {msg}") from None
    if root is None:
        raise HandFormatError(f"The {what} has no root element.")
    if root.getroottree().docinfo.doctype:  # belt and braces: the scan above should have caught it
        raise UnsafeBundleError(f"The {what} declares a DOCTYPE; remove it.")
    return root


def check_xml(data: bytes | str, *, what: str = "hand description") -> str:
    """Decode, scan and parse a hand description; return its text when it is safe and well-formed.

    Raises :class:`UnsafeBundleError` for DTDs, entities and external-content markup (found before any
    parser sees the text) and :class:`HandFormatError` for text that is not UTF-8 or not well-formed XML.
    """
    text = decode_xml(data, what=what)
    parse_xml(text, what=what)
    return text


def root_tag(element: etree._Element) -> str:
    """The local name of an element's tag (namespace dropped)."""
    return etree.QName(element).localname


def detect_format(root_element: etree._Element, *, what: str = "hand description") -> HandFormat:
    """``"urdf"`` for a ``<robot>`` root, ``"mjcf"`` for a ``<mujoco>``, else :class:`HandFormatError`."""
    tag = root_tag(root_element)
    if tag == "robot":
        return "urdf"
    if tag == "mujoco":
        return "mjcf"
    raise HandFormatError(f"The {what} has root element <{tag}>; expected <robot> (URDF) or <mujoco> (MJCF).")


def file_references(text: str, fmt: HandFormat) -> list[tuple[str, str]]:
    """Every file or folder path the description names, as ``(kind, path)`` in document order.

    URDF: ``("mesh", filename)`` for ``<mesh filename>``, ``("texture", filename)`` for
    ``<texture filename>``. MJCF: ``(tag, value)`` for the file attributes of ``<mesh>``, ``<texture>``,
    ``<hfield>``, ``<skin>``, ``<include>``, ``<model>``, and ``(attribute, value)`` for
    ``<compiler meshdir/assetdir/texturedir/strippath>``. Empty values are skipped. ``text`` must be
    checked XML.
    """
    root = parse_xml(text)
    refs: list[tuple[str, str]] = []
    for el in root.iter(etree.Element):
        tag = root_tag(el)
        if fmt == "urdf":
            if tag in ("mesh", "texture"):
                value = (el.get("filename") or "").strip()
                if value:
                    refs.append((tag, value))
            continue
        if tag == "compiler":
            for attr in (*MJCF_DIR_ATTRS, "strippath"):
                value = (el.get(attr) or "").strip()
                if value:
                    refs.append((attr, value))
        for attr in MJCF_FILE_ATTRS.get(tag, ()):
            value = (el.get(attr) or "").strip()
            if value:
                refs.append((tag, value))
    return refs
