#!/usr/bin/env python3
"""What a schema cannot see in docker/k8s/: that the manifests fit together
and fit the server (used by validate.sh after kubeconform).

    lint.py FILE.yaml...             checks; exit 1 with one line per problem
    lint.py --mutations OUT FILE...  writes broken variants of the manifests
                                     into OUT/<case>/ and prints "case stage"
                                     lines (validate.sh proves that each one
                                     is rejected by that stage)

Checks: the Deployment's, Service's and PodDisruptionBudget's selectors select
the pod template; the Service is headless and targets the gRPC port; the
readiness and liveness probes are native gRPC probes on that port; requests
are set; the pod runs as non-root; the server gets --read-only-dir DIR and DIR
is a read-only mount (not subPath) of a ConfigMap of these manifests whose
entries are limit sets (<name>.json, the protobuf JSON of LimitSet, with that
name and a version, so that every replica reports the same versions); the
PodDisruptionBudget leaves room to evict a pod; the metrics port the
server listens on (JOINTLIMITS_METRICS_LISTEN, the image's 0.0.0.0:9464 when
unset) is a container port named `metrics`, not on loopback, and the pod's
prometheus.io/* scrape annotations name it; a ServiceMonitor (monitoring/,
the Prometheus Operator's) selects the Service and scrapes its metrics port
with only the fields it knows.
"""

import copy
import json
import os
import re
import sys

import yaml

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")
IMAGE_METRICS_LISTEN = "0.0.0.0:9464"  # docker/Dockerfile's ENV
DURATION_RE = re.compile(r"^[0-9]+(ms|s|m|h)$")
SERVICEMONITOR_SPEC = {"selector", "endpoints", "namespaceSelector", "jobLabel",
                       "targetLabels", "podTargetLabels", "sampleLimit"}
SERVICEMONITOR_ENDPOINT = {"port", "path", "interval", "scrapeTimeout", "scheme",
                           "honorLabels", "relabelings", "metricRelabelings"}


def load(files):
    docs = []
    for path in files:
        with open(path, encoding="utf-8") as f:
            for d in yaml.safe_load_all(f):
                if d:
                    docs.append((path, d))
    return docs


def selects(selector, labels):
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


def check(docs):
    problems = []

    def bad(path, doc, msg):
        problems.append(f"{path}: {doc.get('kind')} {doc.get('metadata', {}).get('name')}: {msg}")

    by_kind = {}
    for path, d in docs:
        by_kind.setdefault(d.get("kind"), []).append((path, d))
    configmaps = {d["metadata"]["name"]: (p, d) for p, d in by_kind.get("ConfigMap", [])}

    deployments = by_kind.get("Deployment", [])
    if not deployments:
        problems.append("no Deployment")
    templates = []
    for path, d in deployments:
        spec = d["spec"]
        tpl = spec["template"]
        labels = tpl.get("metadata", {}).get("labels", {})
        templates.append((labels, tpl, spec))
        if not selects(spec["selector"].get("matchLabels", {}), labels):
            bad(path, d, "selector.matchLabels does not select the pod template's labels")
        pod = tpl["spec"]
        psc = pod.get("securityContext", {})
        volumes = {v["name"]: v for v in pod.get("volumes", [])}
        for c in pod["containers"]:
            csc = c.get("securityContext", {})
            if not (psc.get("runAsNonRoot") or csc.get("runAsNonRoot")):
                bad(path, d, f"container {c['name']}: runAsNonRoot is not set")
            if 0 in (psc.get("runAsUser"), csc.get("runAsUser")):
                bad(path, d, f"container {c['name']}: runs as uid 0")
            ports = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}
            for probe in ("readinessProbe", "livenessProbe"):
                pr = c.get(probe)
                if not pr or "grpc" not in pr:
                    bad(path, d, f"container {c['name']}: {probe} is not a native gRPC probe")
                elif pr["grpc"].get("port") not in ports.values():
                    bad(path, d, f"container {c['name']}: {probe} port {pr['grpc'].get('port')} "
                                 f"is not a container port ({sorted(ports.values())})")
            req = c.get("resources", {}).get("requests", {})
            for r in ("cpu", "memory"):
                if r not in req:
                    bad(path, d, f"container {c['name']}: no {r} request")
            args = c.get("args", []) + c.get("command", [])
            ro_dirs = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--read-only-dir"]
            ro_dirs += [a.split("=", 1)[1] for a in args if a.startswith("--read-only-dir=")]
            if not ro_dirs:
                bad(path, d, f"container {c['name']}: no --read-only-dir")
            for ro in ro_dirs:
                mounts = [m for m in c.get("volumeMounts", []) if m["mountPath"].rstrip("/") == ro.rstrip("/")]
                if not mounts:
                    bad(path, d, f"--read-only-dir {ro} is not a volume mount")
                    continue
                m = mounts[0]
                if not m.get("readOnly"):
                    bad(path, d, f"the mount at {ro} is not readOnly")
                if m.get("subPath") or m.get("subPathExpr"):
                    bad(path, d, f"the mount at {ro} uses subPath (it would never see updates)")
                vol = volumes.get(m["name"])
                cm = (vol or {}).get("configMap")
                if not cm:
                    bad(path, d, f"the mount at {ro} is not a ConfigMap volume")
                elif cm.get("name") not in configmaps:
                    bad(path, d, f"ConfigMap {cm.get('name')} is not in these manifests")
                elif cm.get("items"):
                    bad(path, d, f"ConfigMap volume {m['name']} lists items (new sets would not appear)")

    # The metrics port: where the server listens, what the pod declares and
    # what the scrape annotations say.
    for labels, tpl, _ in templates:
        meta = tpl.get("metadata", {})
        for c in tpl["spec"]["containers"]:
            env = {e["name"]: e.get("value") for e in c.get("env", [])}
            listen = env.get("JOINTLIMITS_METRICS_LISTEN", IMAGE_METRICS_LISTEN)
            if listen == "off":
                continue
            host, _, port = listen.rpartition(":")
            named = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}
            if host in ("localhost", "[::1]") or host.startswith("127."):
                problems.append(f"container {c['name']}: metrics on {listen}: loopback, "
                                "Prometheus could not reach it")
            if str(named.get("metrics")) != port:
                problems.append(f"container {c['name']}: metrics listen on port {port}, but the "
                                f"container port named metrics is {named.get('metrics')}")
            ann = meta.get("annotations", {})
            if ann.get("prometheus.io/scrape") == "true":
                if ann.get("prometheus.io/port") != port:
                    problems.append(f"pod annotation prometheus.io/port {ann.get('prometheus.io/port')!r} "
                                    f"is not the metrics port {port}")
                if ann.get("prometheus.io/path", "/metrics") != "/metrics":
                    problems.append(f"pod annotation prometheus.io/path {ann.get('prometheus.io/path')!r}: "
                                    "the server serves /metrics")

    for path, d in by_kind.get("ServiceMonitor", []):
        if d.get("apiVersion") != "monitoring.coreos.com/v1":
            bad(path, d, f"apiVersion {d.get('apiVersion')!r}, want monitoring.coreos.com/v1")
        spec = d.get("spec", {})
        for key in set(spec) - SERVICEMONITOR_SPEC:
            bad(path, d, f"spec.{key}: not a ServiceMonitor field")
        selector = spec.get("selector", {}).get("matchLabels", {})
        chosen = [s for _, s in by_kind.get("Service", [])
                  if selects(selector, s.get("metadata", {}).get("labels", {}))]
        if not chosen:
            bad(path, d, "selector selects no Service of these manifests")
        if not spec.get("endpoints"):
            bad(path, d, "no endpoints")
        for e in spec.get("endpoints", []):
            for key in set(e) - SERVICEMONITOR_ENDPOINT:
                bad(path, d, f"endpoint field {key}: not a ServiceMonitor field")
            for s in chosen:
                names = {p.get("name") for p in s["spec"].get("ports", [])}
                if e.get("port") not in names:
                    bad(path, d, f"endpoint port {e.get('port')!r} is no port of Service "
                                 f"{s['metadata']['name']} ({sorted(n for n in names if n)})")
            if e.get("path", "/metrics") != "/metrics":
                bad(path, d, f"endpoint path {e.get('path')!r}: the server serves /metrics")
            for key in ("interval", "scrapeTimeout"):
                if key in e and not DURATION_RE.match(str(e[key])):
                    bad(path, d, f"endpoint {key} {e[key]!r} is not a duration")

    def selects_a_template(selector):
        return any(selects(selector, labels) for labels, _, _ in templates)

    services = by_kind.get("Service", [])
    if not services:
        problems.append("no Service")
    for path, d in services:
        spec = d["spec"]
        if spec.get("clusterIP") != "None":
            bad(path, d, "not headless (clusterIP: None): gRPC clients could not balance across replicas")
        if not selects_a_template(spec.get("selector", {})):
            bad(path, d, "selector selects no pod template")
        for p in spec.get("ports", []):
            target = p.get("targetPort", p["port"])
            ok = False
            for labels, tpl, _ in templates:
                if not selects(spec.get("selector", {}), labels):
                    continue
                for c in tpl["spec"]["containers"]:
                    for cp in c.get("ports", []):
                        if target in (cp.get("name"), cp["containerPort"]):
                            ok = True
            if not ok:
                bad(path, d, f"port {p.get('name')}: targetPort {target} is no container port")

    pdbs = by_kind.get("PodDisruptionBudget", [])
    if not pdbs:
        problems.append("no PodDisruptionBudget")
    for path, d in pdbs:
        spec = d["spec"]
        if not selects_a_template(spec.get("selector", {}).get("matchLabels", {})):
            bad(path, d, "selector selects no pod template")
        for labels, _, dspec in templates:
            if selects(spec.get("selector", {}).get("matchLabels", {}), labels):
                replicas = dspec.get("replicas", 1)
                mina = spec.get("minAvailable")
                if isinstance(mina, int) and mina >= replicas:
                    bad(path, d, f"minAvailable {mina} >= replicas {replicas}: no pod could ever be evicted")
                if spec.get("maxUnavailable") in (0, "0%"):
                    bad(path, d, "maxUnavailable 0: no pod could ever be evicted")

    for name, (path, d) in configmaps.items():
        data = d.get("data", {})
        size = sum(len(k) + len(v.encode()) for k, v in data.items())
        if size > 1 << 20:
            bad(path, d, f"{size} bytes: more than a ConfigMap holds (1 MiB)")
        if not data:
            bad(path, d, "no limit sets")
        for key, text in data.items():
            stem = key[:-5] if key.endswith(".json") else None
            if not stem or not NAME_RE.match(stem):
                bad(path, d, f"key {key}: not <name>.json with a valid limit-set name")
                continue
            try:
                ls = json.loads(text)
            except ValueError as e:
                bad(path, d, f"{key}: not JSON: {e}")
                continue
            if not isinstance(ls, dict) or ls.get("name") != stem:
                bad(path, d, f"{key}: its name is {ls.get('name') if isinstance(ls, dict) else None!r}, not {stem!r}")
                continue
            try:
                version = int(ls.get("version") or 0)
            except (TypeError, ValueError):
                version = -1
            if version <= 0:
                bad(path, d, f"{key}: no \"version\" (replicas would each count their own versions)")
            joints = ls.get("joints")
            if not isinstance(joints, list) or not joints or not all(
                    isinstance(j, dict) and j.get("joint") for j in joints):
                bad(path, d, f"{key}: no joints, or a joint without a name")
    return problems


# --- broken variants, each of which validate.sh requires to be rejected ------

def _first(docs, kind):
    for _, d in docs:
        if d.get("kind") == kind:
            return d
    raise SystemExit(f"lint.py --mutations: no {kind} in the manifests")


def _container(docs):
    return _first(docs, "Deployment")["spec"]["template"]["spec"]["containers"][0]


def _rename(dct, old, new):
    dct[new] = dct.pop(old)


# case: (the stage that must reject it, the change)
MUTATIONS = {
    # Caught by the schemas (kubeconform -strict).
    "misspelt-field": ("kubeconform", lambda ds: _rename(_container(ds), "readinessProbe", "readinesProbe")),
    "wrong-type": ("kubeconform", lambda ds: _first(ds, "Deployment")["spec"].__setitem__("replicas", "three")),
    "missing-required": ("kubeconform", lambda ds: _first(ds, "Deployment")["spec"].pop("selector")),
    "bad-quantity": ("kubeconform", lambda ds: _container(ds)["resources"]["requests"].__setitem__("cpu", "lots")),
    "named-grpc-probe-port": ("kubeconform", lambda ds: _container(ds)["livenessProbe"]["grpc"].__setitem__(
        "port", "grpc")),
    "unknown-api-version": ("kubeconform", lambda ds: _first(ds, "PodDisruptionBudget").__setitem__(
        "apiVersion", "policy/v1beta3")),
    # Caught by the checks above.
    "service-selector-mismatch": ("lint", lambda ds: _first(ds, "Service")["spec"]["selector"].__setitem__(
        "app.kubernetes.io/name", "jointlimit")),
    "service-not-headless": ("lint", lambda ds: _first(ds, "Service")["spec"].pop("clusterIP")),
    "http-readiness-probe": ("lint", lambda ds: _container(ds).__setitem__(
        "readinessProbe", {"httpGet": {"path": "/healthz", "port": 50051}})),
    "writable-limit-sets": ("lint", lambda ds: [m.pop("readOnly") for m in _container(ds)["volumeMounts"]
                                                if m.get("readOnly")]),
    "limit-set-not-json": ("lint", lambda ds: _first(ds, "ConfigMap")["data"].__setitem__(
        "broken.json", "{ joints: [ }")),
    "limit-set-without-version": ("lint", lambda ds: _first(ds, "ConfigMap")["data"].__setitem__(
        "elbow.json", json.dumps({"name": "elbow", "joints": [{"joint": "r_elbow"}]}))),
    "scrape-annotation-wrong-port": ("lint", lambda ds: _first(ds, "Deployment")["spec"]["template"][
        "metadata"]["annotations"].__setitem__("prometheus.io/port", "9465")),
    "metrics-on-loopback": ("lint", lambda ds: [e.__setitem__("value", "127.0.0.1:9464")
                                                for e in _container(ds)["env"]
                                                if e["name"] == "JOINTLIMITS_METRICS_LISTEN"]),
    "servicemonitor-unknown-port": ("lint", lambda ds: _first(ds, "ServiceMonitor")["spec"]["endpoints"][0]
                                    .__setitem__("port", "metric")),
    "servicemonitor-selects-nothing": ("lint", lambda ds: _first(ds, "ServiceMonitor")["spec"]["selector"][
        "matchLabels"].__setitem__("app.kubernetes.io/name", "other")),
}


def mutations(out_dir, files):
    base = load(files)
    for case, (stage, mutate) in MUTATIONS.items():
        docs = copy.deepcopy(base)
        mutate(docs)
        d = os.path.join(out_dir, case)
        os.makedirs(d, exist_ok=True)
        by_file = {}
        for path, doc in docs:
            # monitoring/ files (CRDs) stay in a folder of their own.
            sub = "monitoring" if os.path.basename(os.path.dirname(path)) == "monitoring" else ""
            by_file.setdefault(os.path.join(sub, os.path.basename(path)), []).append(doc)
        for name, ds in by_file.items():
            os.makedirs(os.path.dirname(os.path.join(d, name)), exist_ok=True)
            with open(os.path.join(d, name), "w", encoding="utf-8") as f:
                yaml.safe_dump_all(ds, f, sort_keys=False)
        print(case, stage)


def main():
    args = sys.argv[1:]
    if args and args[0] == "--mutations":
        mutations(args[1], args[2:])
        return
    try:
        problems = check(load(args))
    except (KeyError, TypeError, AttributeError, IndexError) as e:
        problems = [f"malformed manifests ({type(e).__name__}: {e}); see kubeconform's verdict"]
    for p in problems:
        print(f"lint: {p}", file=sys.stderr)
    if problems:
        sys.exit(1)
    print(f"lint: {len(args)} files fit together")


if __name__ == "__main__":
    main()
