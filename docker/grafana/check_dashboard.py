#!/usr/bin/env python3
"""Keeps the Grafana dashboard well-formed: its JSON, the model Grafana
loads (unique panel ids, a 24-column grid without overlaps, targets with
refIds and PromQL, the datasource variable the panels name), and every
template variable a query uses defined.

    check_dashboard.py [FILE.json]   exit 1 with one line per problem

tests/server/test_prometheus.py also runs every query of the dashboard
through a real Prometheus scraping a real server (queries() below), so the
metric names and labels it uses are the ones the server exports.
"""

import json
import re
import sys
from pathlib import Path

DEFAULT = Path(__file__).with_name("jointlimits-dashboard.json")
PANEL_TYPES = {"timeseries", "stat", "table", "gauge", "bargauge", "text"}
BUILTINS = {"__rate_interval", "__interval", "__range"}
VAR_RE = re.compile(r"\$\{?([A-Za-z_][A-Za-z0-9_]*)\}?")


def _balanced(expr):
    pairs, stack, quote = {")": "(", "]": "[", "}": "{"}, [], None
    for c in expr:
        if quote:
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        elif c in "([{":
            stack.append(c)
        elif c in pairs:
            if not stack or stack.pop() != pairs[c]:
                return False
    return not stack and quote is None


def check(dash):
    problems = []
    for key, kind in (("title", str), ("uid", str), ("schemaVersion", int),
                      ("panels", list), ("templating", dict)):
        if not isinstance(dash.get(key), kind):
            problems.append(f"{key}: missing or not a {kind.__name__}")
    if problems:
        return problems
    variables = {v.get("name"): v for v in dash["templating"].get("list", [])}
    if variables.get("datasource", {}).get("type") != "datasource":
        problems.append("templating: no datasource variable named datasource")
    ids, cells = set(), {}
    for p in dash["panels"]:
        where = f"panel {p.get('id')} ({p.get('title')!r})"
        if not isinstance(p.get("id"), int) or p["id"] <= 0 or p["id"] in ids:
            problems.append(f"{where}: id not a unique positive integer")
        ids.add(p.get("id"))
        if p.get("type") not in PANEL_TYPES:
            problems.append(f"{where}: type {p.get('type')!r}")
        if not p.get("title"):
            problems.append(f"{where}: no title")
        g = p.get("gridPos", {})
        if not all(isinstance(g.get(k), int) for k in "xywh") or g["w"] < 1 \
                or g["h"] < 1 or g["x"] < 0 or g["y"] < 0 or g["x"] + g["w"] > 24:
            problems.append(f"{where}: gridPos {g} not inside the 24-column grid")
        else:
            for x in range(g["x"], g["x"] + g["w"]):
                for y in range(g["y"], g["y"] + g["h"]):
                    if (x, y) in cells:
                        problems.append(f"{where}: overlaps panel {cells[x, y]}")
                        break
                    cells[x, y] = p.get("id")
                else:
                    continue
                break
        if p.get("datasource", {}).get("uid") != "${datasource}":
            problems.append(f"{where}: datasource is not ${{datasource}}")
        targets = p.get("targets") or []
        if p.get("type") != "text" and not targets:
            problems.append(f"{where}: no targets")
        refs = [t.get("refId") for t in targets]
        if len(set(refs)) != len(refs) or not all(refs):
            problems.append(f"{where}: refIds missing or repeated: {refs}")
        for t in targets:
            expr = t.get("expr", "")
            if not expr.strip():
                problems.append(f"{where} {t.get('refId')}: empty expr")
            if not _balanced(expr):
                problems.append(f"{where} {t.get('refId')}: unbalanced brackets or quotes")
            for name in VAR_RE.findall(expr):
                if name not in variables and name not in BUILTINS:
                    problems.append(f"{where} {t.get('refId')}: ${name} is not defined")
    return problems


def queries(dash, rate_interval="10s", job=".*"):
    """(panel title, PromQL) of every target, the variables filled in."""
    out = []
    for p in dash["panels"]:
        for t in p.get("targets", []):
            expr = (t["expr"].replace("$__rate_interval", rate_interval)
                    .replace("$__interval", rate_interval)
                    .replace("$__range", "1h").replace("$job", job))
            out.append((f"{p['title']} {t['refId']}", expr))
    return out


def main():
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    try:
        dash = json.loads(path.read_text())
    except ValueError as e:
        print(f"check_dashboard: {path}: not JSON: {e}", file=sys.stderr)
        sys.exit(1)
    problems = check(dash)
    for p in problems:
        print(f"check_dashboard: {path}: {p}", file=sys.stderr)
    if problems:
        sys.exit(1)
    print(f"check_dashboard: {path.name}: {len(dash['panels'])} panels, "
          f"{len(queries(dash))} queries, well-formed")


if __name__ == "__main__":
    main()
