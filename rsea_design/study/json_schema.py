"""JSON Schemas of the YAML files the toolkit reads, generated from their pydantic models.

The study file's ``smc`` section is :class:`rsea_design.smc.config.SmcConfig` (an editor
completes ``smc.*`` keys as well). ``rsea-design schema`` prints these, and the docs'
YAML reference is generated from them: neither is written by hand.

>>> schema = study_schema()
>>> schema["title"], "actuator" in schema["properties"]
('StudyConfig', True)
>>> "layers" in smc_schema()["properties"]
True
"""

from __future__ import annotations

from typing import Any

from ..smc.config import SmcConfig
from .schema import StudyConfig

__all__ = ["SCHEMAS", "smc_schema", "study_schema"]

_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def smc_schema() -> dict[str, Any]:
    """The JSON Schema of a study's ``smc`` section (what ``rsea-design smc`` reads of a study)."""
    schema = SmcConfig.model_json_schema(mode="validation")
    return {"$schema": _DIALECT, **schema}


def study_schema() -> dict[str, Any]:
    """The JSON Schema of a study file (its ``smc`` section the SMC model's)."""
    return {"$schema": _DIALECT, **StudyConfig.model_json_schema(mode="validation")}


#: The schemas ``rsea-design schema`` prints, by name.
SCHEMAS = {"study": study_schema, "smc": smc_schema}
