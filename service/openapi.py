"""``openapi.yaml``: the contract, generated from the app (``unigrasp openapi``) and checked by a test."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from service.app import create_app
from service.config import Settings


def openapi_document() -> dict[str, Any]:
    """The app's OpenAPI document, independent of the machine's settings."""
    doc = create_app(Settings(data_dir=Path("unused"))).openapi()
    return json.loads(json.dumps(doc))  # plain JSON types only


def dump(doc: dict[str, Any]) -> str:
    try:
        import yaml
    except ImportError as e:  # pragma: no cover - a dev tool
        raise SystemExit("writing openapi.yaml needs PyYAML: pip install 'unigrasp[dev]'") from e
    text: str = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=100)
    return text


def write_openapi(path: Path) -> None:
    Path(path).write_text(dump(openapi_document()))
