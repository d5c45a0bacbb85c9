"""JSON Schemas of the YAML files the toolkit reads, generated from their pydantic models.

The study file's ``smc`` section is validated by the smc package's own model
(:class:`rsea_design.smc.config.SmcConfig`); in the schema it is that model's schema, so that an
editor completes ``smc.*`` keys as well. ``rsea-design schema`` prints these, and the docs'
YAML reference is generated from them: neither is written by hand.

>>> schema = study_schema()
>>> schema["title"], "actuator" in schema["properties"]
('StudyConfig', True)
>>> "layers" in smc_schema()["properties"]
True
"""

from __future__ import annotations

import copy
from typing import Any

from ..smc.config import SmcConfig
from .schema import StudyConfig

__all__ = ["SCHEMAS", "smc_schema", "study_schema"]

_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def smc_schema() -> dict[str, Any]:
    """The JSON Schema of an SMC config (a study's ``smc`` section, or a file for ``rsea-design smc``)."""
    schema = SmcConfig.model_json_schema(mode="validation")
    return {"$schema": _DIALECT, **schema}


def study_schema() -> dict[str, Any]:
    """The JSON Schema of a study file, with the ``smc`` section's own model inlined."""
    schema = copy.deepcopy(StudyConfig.model_json_schema(mode="validation"))
    smc = SmcConfig.model_json_schema(mode="validation")
    defs = schema.setdefault("$defs", {})
    smc_defs = smc.pop("$defs", {})
    # the two models name some sections alike (ActuatorSection, UncertaintySection): keep the
    # smc model's apart under an Smc prefix, and point its references there
    renamed = {n: (f"Smc{n}" if n in defs else n) for n in smc_defs}
    refs = {f"#/$defs/{old}": f"#/$defs/{new}" for old, new in renamed.items()}

    def _rename(node: Any) -> Any:
        if isinstance(node, dict):
            return {k: (refs.get(v, v) if k == "$ref" else _rename(v)) for k, v in node.items()}
        if isinstance(node, list):
            return [_rename(v) for v in node]
        return node

    for old, sub in smc_defs.items():
        defs[renamed[old]] = _rename(sub)
    smc = _rename(smc)
    description = schema["properties"]["smc"].get("description") or smc.get("description", "")
    schema["properties"]["smc"] = {"anyOf": [smc, {"type": "null"}], "default": None,
                                   "description": description}
    return {"$schema": _DIALECT, **schema}


#: The schemas ``rsea-design schema`` prints, by name.
SCHEMAS = {"study": study_schema, "smc": smc_schema}
