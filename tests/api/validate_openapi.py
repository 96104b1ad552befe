#!/usr/bin/python3
"""Validates api/openapi.json against the OpenAPI 3.1 schema.

usage: validate_openapi.py DOCUMENT SCHEMA

SCHEMA is tests/api/openapi-3.1-schema.json: the OpenAPI Initiative's
published schema for 3.1 documents (https://spec.openapis.org/oas/3.1/schema/2022-10-07,
Apache-2.0), kept in the repo so the check runs offline. It checks the
document's structure, not the JSON Schemas inside it. Runs on Debian's
python3-jsonschema (4.10, draft 2020-12).
"""
import copy
import json
import sys

import jsonschema


def errors_of(validator, doc):
    return sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))


def main():
    with open(sys.argv[1], encoding="utf-8") as f:
        doc = json.load(f)
    with open(sys.argv[2], encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)

    # The check must be able to fail: a document without info, and one with
    # a response lacking its description, are refused.
    broken = copy.deepcopy(doc)
    del broken["info"]
    if not errors_of(validator, broken):
        print("the schema accepted a document without info: the check is vacuous")
        return 1
    broken = copy.deepcopy(doc)
    del broken["paths"]["/healthz"]["get"]["responses"]["200"]["description"]
    if not errors_of(validator, broken):
        print("the schema accepted a response without a description: the check is vacuous")
        return 1

    errors = errors_of(validator, doc)
    for e in errors:
        print("/".join(str(p) for p in e.absolute_path) + ": " + e.message[:300])
    print(f"{sys.argv[1]}: {len(errors)} schema errors")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
