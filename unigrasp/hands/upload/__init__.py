"""Untrusted input: an uploaded description or archive becomes a confined :class:`Bundle`.

Every check that stands between a hostile file and the rest of the code lives here: XML without
entities or DTDs (:mod:`.xml_safety`), archive extraction with size, ratio, count and path caps
(:mod:`.archives`), references resolved inside the bundle only (:mod:`.bundle`), and mesh counts
checked before parsing (:mod:`.meshes`).
"""
