#!/usr/bin/env python3
"""Kubernetes' OpenAPI v2 document (api/openapi-spec/swagger.json of the
k8s.io/kubernetes module) -> one standalone, strict JSON schema per kind, named
as kubeconform looks them up: `{kind}-{group}-{version}.json` (lower case; the
group's first DNS label, none for the core group), e.g. deployment-apps-v1.json,
service-v1.json, poddisruptionbudget-policy-v1.json.

What yannh/kubernetes-json-schema's "-standalone-strict" schemas are, made
here from the swagger document of a given release:
  - standalone: every $ref is resolved inside the file (the definitions a kind
    reaches are copied under "definitions");
  - strict: every object with listed properties gets additionalProperties:
    false, so a misspelt or misplaced field fails;
  - IntOrString accepts a string or an integer, Quantity a number or a
    string in the quantity syntax (as the API server does);
  - apiVersion and kind must be the kind's own.

    openapi2jsonschema.py SWAGGER_JSON OUT_DIR
"""

import json
import os
import sys

INT_OR_STRING = "io.k8s.apimachinery.pkg.util.intstr.IntOrString"
QUANTITY = "io.k8s.apimachinery.pkg.api.resource.Quantity"
PREFIX = "#/definitions/"
# resource.Quantity's text form (apimachinery's own pattern for it).
QUANTITY_PATTERN = (r"^(\+|-)?(([0-9]+(\.[0-9]*)?)|(\.[0-9]+))"
                    r"(([KMGTPE]i)|[numkMGTPE]|([eE](\+|-)?(([0-9]+(\.[0-9]*)?)|(\.[0-9]+))))?$")


def fix(node):
    """Rewrites one schema tree in place: strictness and the special types."""
    if isinstance(node, list):
        for n in node:
            fix(n)
        return
    if not isinstance(node, dict):
        return
    if node.get("format") == "int-or-string":
        node.pop("type", None)
        node.pop("format", None)
        node["oneOf"] = [{"type": "string"}, {"type": "integer"}]
    for v in node.values():
        fix(v)
    if "properties" in node and "additionalProperties" not in node:
        node["additionalProperties"] = False


def refs(node, out):
    if isinstance(node, dict):
        r = node.get("$ref")
        if isinstance(r, str) and r.startswith(PREFIX):
            out.add(r[len(PREFIX):])
        for v in node.values():
            refs(v, out)
    elif isinstance(node, list):
        for v in node:
            refs(v, out)


def closure(name, defs):
    seen, todo = set(), [name]
    while todo:
        n = todo.pop()
        if n in seen or n not in defs:
            continue
        seen.add(n)
        found = set()
        refs(defs[n], found)
        todo.extend(found - seen)
    return seen


def main():
    swagger_path, out_dir = sys.argv[1], sys.argv[2]
    with open(swagger_path, encoding="utf-8") as f:
        defs = json.load(f)["definitions"]
    for d in defs.values():
        fix(d)
    if INT_OR_STRING in defs:
        defs[INT_OR_STRING] = {"oneOf": [{"type": "string"}, {"type": "integer"}]}
    if QUANTITY in defs:
        defs[QUANTITY] = {"oneOf": [{"type": "string", "pattern": QUANTITY_PATTERN},
                                    {"type": "number"}]}

    os.makedirs(out_dir, exist_ok=True)
    written = 0
    for name, d in defs.items():
        for gvk in d.get("x-kubernetes-group-version-kind", []):
            group, version, kind = gvk.get("group", ""), gvk["version"], gvk["kind"]
            if kind.endswith("List") or "properties" not in d:
                continue
            api_version = f"{group}/{version}" if group else version
            schema = json.loads(json.dumps(d))
            props = schema["properties"]
            if "apiVersion" in props:
                props["apiVersion"] = dict(props["apiVersion"], enum=[api_version])
            if "kind" in props:
                props["kind"] = dict(props["kind"], enum=[kind])
            need = closure(name, defs) - {name}
            schema["definitions"] = {n: defs[n] for n in sorted(need)}
            # Refs to itself (none for built-in kinds) would point here.
            text = json.dumps(schema, sort_keys=True).replace(
                f'"{PREFIX}{name}"', '"#"')
            suffix = f"-{group.split('.')[0]}-{version}" if group else f"-{version}"
            path = os.path.join(out_dir, f"{kind.lower()}{suffix}.json")
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
            written += 1
    if written == 0:
        sys.exit(f"{swagger_path}: no kinds found")
    print(f"openapi2jsonschema: {written} schemas in {out_dir}", file=sys.stderr)


if __name__ == "__main__":
    main()
