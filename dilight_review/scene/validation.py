"""Validation of JSON documents against the JSON Schemas shipped in ``dilight_review/schemas``."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import TYPE_CHECKING, Any

from dilight_review.errors import InputError

if TYPE_CHECKING:
    import jsonschema


@cache
def _validator(schema_name: str) -> jsonschema.protocols.Validator:
    import jsonschema

    text = resources.files("dilight_review.schemas").joinpath(schema_name).read_text("utf-8")
    schema = json.loads(text)
    validator_class = jsonschema.validators.validator_for(schema)
    validator_class.check_schema(schema)
    return validator_class(schema)


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def parse_json(data: bytes | str, source: object = "") -> Any:
    """Parse JSON text or UTF-8 bytes strictly (no NaN or Infinity, which JSON does not have).

    Raises:
        InputError: naming ``source`` when the data is not UTF-8, empty, or not valid JSON.
    """
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8-sig")
        except UnicodeDecodeError as error:
            raise InputError(source, "", f"the file is not UTF-8 text (byte {error.start})"
                             ) from None
    if not data.strip():
        raise InputError(source, "", "the file is empty")
    try:
        return json.loads(data, parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise InputError(source, f"line {error.lineno}, column {error.colno}",
                         f"not valid JSON: {error.msg}") from None
    except ValueError as error:
        raise InputError(source, "", f"not valid JSON: {error}") from None
    except RecursionError:
        raise InputError(source, "", "not valid JSON: nested too deeply") from None


def field_path(path: Any) -> str:
    """``layers[2].threshold`` from a jsonschema error path such as ``[layers, 2, threshold]``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(document)"


def validate_document(document: Any, schema_name: str, source: object = "") -> None:
    """Check ``document`` against the named schema.

    Raises:
        InputError: for the first error (by field path), naming the field path and the problem.
    """
    errors = sorted(_validator(schema_name).iter_errors(document),
                    key=lambda error: (len(error.absolute_path), list(map(str, error.path))))
    if errors:
        error = errors[0]
        message = error.message
        if len(message) > 160:
            message = message[:157] + "..."
        raise InputError(source, field_path(error.absolute_path), message)
