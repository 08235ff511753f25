"""openapi.yaml is what the app generates, a valid OpenAPI document, and agrees with docs/API.md."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from service.openapi import dump, openapi_document

ROOT = Path(__file__).resolve().parents[2]
API_MD = (ROOT / "docs" / "API.md").read_text()


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return openapi_document()


def test_openapi_yaml_is_generated_from_the_app(doc: dict[str, Any]) -> None:
    committed = (ROOT / "openapi.yaml").read_text()
    assert committed == dump(doc), "openapi.yaml is stale: run `unigrasp openapi -o openapi.yaml`"


def test_openapi_yaml_is_valid(doc: dict[str, Any]) -> None:
    from openapi_spec_validator import validate

    validate(yaml.safe_load((ROOT / "openapi.yaml").read_text()))


def test_routes_match_the_api_page(doc: dict[str, Any]) -> None:
    documented = set(re.findall(r"^\| `(GET|POST|DELETE) (/\S+)`", API_MD, flags=re.M))
    served = {(m.upper(), p.replace("{hand_id}", "{id}")) for p, ops in doc["paths"].items() for m in ops}
    assert documented == served


def _examples() -> list[Any]:
    return [json.loads(block) for block in re.findall(r"```json\n(.*?)\n```", API_MD, flags=re.S)]


def _props(doc: dict[str, Any], name: str) -> set[str]:
    return set(doc["components"]["schemas"][name]["properties"])


def test_every_field_of_the_examples_is_in_the_schemas_and_back(doc: dict[str, Any]) -> None:
    hand, request, response = _examples()
    pairs = [
        (hand, "Hand"), (hand["fingers"][0], "FingerOut"), (hand["joints"][0], "JointOut"),
        (request, "GraspRequest"), (request["support_plane"], "SupportPlane"),
        (response, "GraspResponse"), (response["grasps"][0], "GraspOut"), (response["stats"], "Stats"),
        (response["timing_ms"], "Timing"), (response["grasps"][0]["contacts"][0], "Contact"),
        (response["grasps"][0]["hand_pose"], "Pose"), (response["model"], "ModelRef"),
    ]
    for example, schema in pairs:
        assert set(example) == _props(doc, schema), schema
    params = _props(doc, "GraspParams")
    assert params == _props(doc, "GraspRequest") - {"points", "normals"}
    for field in _props(doc, "HandOptions") | params:
        assert f"`{field}`" in API_MD or f'"{field}"' in API_MD, f"{field} is not documented in docs/API.md"


def test_settings_are_documented() -> None:
    from service.config import Settings

    documented = set(re.findall(r"`(UNIGRASP_[A-Z_]+)`", API_MD))
    fields = {f"UNIGRASP_{name.upper()}" for name in Settings.model_fields}
    assert fields <= documented, fields - documented
