#!/usr/bin/python3
"""Validates a tileset.json against the 3D Tiles 1.1 JSON schema.

usage: validate_tileset.py TILESET SCHEMA_DIR

SCHEMA_DIR is tests/api/3d-tiles-schema: tileset.schema.json and the files it
references, from CesiumGS/3d-tiles (CC BY 4.0; its README.md says which
commit), kept in the repo so the check runs offline. $refs are resolved
against the files of that folder alone (never the network). Runs on
Debian's python3-jsonschema (4.10, draft 2020-12).
"""
import copy
import json
import pathlib
import sys

import jsonschema


def main():
    with open(sys.argv[1], encoding="utf-8") as f:
        tileset = json.load(f)
    folder = pathlib.Path(sys.argv[2]).resolve()
    store = {}
    for path in folder.rglob("*.schema.json"):
        with open(path, encoding="utf-8") as f:
            store[path.as_uri()] = json.load(f)
    root_uri = (folder / "tileset.schema.json").as_uri()
    schema = store[root_uri]
    jsonschema.Draft202012Validator.check_schema(schema)

    def refuse_remote(uri):
        raise jsonschema.RefResolutionError(f"{uri} is not among the vendored schema files")

    resolver = jsonschema.RefResolver(root_uri, schema, store=store,
                                      handlers={"http": refuse_remote, "https": refuse_remote})
    validator = jsonschema.Draft202012Validator(schema, resolver=resolver)

    # The check must be able to fail: a tileset without its asset, and one
    # whose root has a negative geometric error, are refused.
    broken = copy.deepcopy(tileset)
    del broken["asset"]
    if not list(validator.iter_errors(broken)):
        print("the schema accepted a tileset without asset: the check is vacuous")
        return 1
    broken = copy.deepcopy(tileset)
    broken["root"]["geometricError"] = -1
    if not list(validator.iter_errors(broken)):
        print("the schema accepted a negative geometricError: the check is vacuous")
        return 1

    errors = sorted(validator.iter_errors(tileset), key=lambda e: list(e.absolute_path))
    for e in errors[:20]:
        print(f"{'/'.join(str(p) for p in e.absolute_path)}: {e.message}")
    if errors:
        return 1
    print("tileset.json is valid 3D Tiles 1.1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
