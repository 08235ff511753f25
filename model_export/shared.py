"""Weights that several PSSN graphs of one folder hold with the same bytes, stored once.

The 4- and 5-finger networks are grown from the 3-finger one (:mod:`training.grow`) with its first three stages
frozen, so their graphs carry the same encoder and stage weights as ``pssn_3f.onnx``: about 13 MB each, written
three times. :func:`share_weights` moves every initialiser that two or more of the folder's graphs hold
bit for bit into one file, :data:`SHARED_FILE`, as ONNX external data (each graph keeps its initialisers'
names, with a location, offset and length in that file instead of the bytes); ONNX Runtime and ``onnx.load``
read it from beside the graph. The graphs compute what they computed. It runs over all the folder's PSSN graphs
after every export, so a graph exported again (``unigrasp export --add``) is shared afresh with the others,
and a folder whose graphs share nothing keeps no shared file. The manifest names the file (role ``weights``)
with its sha256, and each graph's entry lists it under ``external_data``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

SHARED_FILE = "pssn_shared.weights"
#: Its role in the manifest (the service opens no session for it).
SHARED_ROLE = "weights"
#: Initialisers smaller than this many bytes stay in their graphs (the biases and norms, 0.27 MB of the 3-finger
#: graph's 11.7 MB; a fresh network's norms, all ones or zeros, would match across graphs).
MIN_SHARED_BYTES = 65536
#: Offsets in the shared file are multiples of this (ONNX Runtime may map the file).
ALIGN = 4096
_DATA_FIELDS = ("float_data", "int32_data", "int64_data", "double_data", "uint64_data", "string_data")


Key = tuple[int, tuple[int, ...], str]  # an initialiser's data type, shape and sha256 of its bytes


def share_weights(folder: Path, files: list[str]) -> dict[str, list[str]]:
    """Store the initialisers that two or more of ``folder``'s graphs ``files`` hold with equal bytes once, in
    ``folder/SHARED_FILE`` (rewritten; removed when nothing is shared). -> {file: [the data files it reads]}."""
    import onnx
    from onnx import TensorProto, numpy_helper

    folder = Path(folder)
    models = {f: onnx.load(str(folder / f)) for f in files}  # any external data is read in now ...
    was_shared = set()
    keys: dict[str, list[Key | None]] = {}  # per graph, per initialiser: its key, None below MIN_SHARED_BYTES
    owners: dict[Key, set[str]] = {}
    data: dict[Key, bytes] = {}
    for f, model in models.items():
        keys[f] = []
        for init in model.graph.initializer:
            if init.data_location == TensorProto.EXTERNAL:  # ... with the tensor still marked external
                del init.external_data[:]
                init.data_location = TensorProto.DEFAULT
                was_shared.add(f)
            raw = numpy_helper.to_array(init).tobytes()
            key = (init.data_type, tuple(init.dims), hashlib.sha256(raw).hexdigest())
            keys[f].append(key if len(raw) >= MIN_SHARED_BYTES else None)
            if len(raw) >= MIN_SHARED_BYTES:
                owners.setdefault(key, set()).add(f)
                data[key] = raw
    shared = sorted(k for k, fs in owners.items() if len(fs) > 1)
    offsets: dict[Key, int] = {}
    tmp = folder / f".{SHARED_FILE}.tmp-{os.getpid()}"
    try:
        with tmp.open("wb") as out:
            for key in shared:
                out.write(b"\0" * (-out.tell() % ALIGN))
                offsets[key] = out.tell()
                out.write(data[key])
        uses = _point_at(models, keys, offsets, data)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if shared:
        os.replace(tmp, folder / SHARED_FILE)
    else:
        tmp.unlink()
        (folder / SHARED_FILE).unlink(missing_ok=True)
    for f, model in models.items():
        if uses[f] or f in was_shared:  # a graph that holds all its weights and did before is left as it is
            onnx.save(model, str(folder / f))
    return uses


def _point_at(models: dict[str, Any], keys: dict[str, list[Key | None]], offsets: dict[Key, int],
              data: dict[Key, bytes]) -> dict[str, list[str]]:
    """Point every initialiser of ``models`` whose bytes are at ``offsets`` of the shared file there."""
    from onnx import TensorProto
    from onnx.external_data_helper import set_external_data

    uses: dict[str, list[str]] = {}
    for f, model in models.items():
        uses[f] = []
        for init, key in zip(model.graph.initializer, keys[f], strict=True):
            if key is None or key not in offsets:
                continue
            for name in _DATA_FIELDS:
                init.ClearField(name)
            init.raw_data = data[key]  # set_external_data asks for it; the bytes then go
            set_external_data(init, SHARED_FILE, offset=offsets[key], length=len(data[key]))
            init.ClearField("raw_data")
            init.data_location = TensorProto.EXTERNAL
            uses[f] = [SHARED_FILE]
    return uses
