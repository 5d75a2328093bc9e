#!/usr/bin/env bash
# Validates the Kubernetes manifests: docker/k8s/*.yaml, or the files given.
#
#   docker/k8s/validate.sh [FILE.yaml...]
#
# 1. kubeconform -strict (installed from the Go module proxy with `go install`)
#    against the JSON schemas of each Kubernetes release in
#    $JOINTLIMITS_KUBE_VERSIONS. The schemas are made here, offline from
#    GitHub: `go mod download k8s.io/kubernetes@vX.Y.Z` (the Go module proxy,
#    checked against the Go checksum database) brings that release's own
#    api/openapi-spec/swagger.json, and openapi2jsonschema.py turns it into
#    kubeconform's standalone strict per-kind schemas.
# 2. lint.py: that the manifests fit together and fit the server (selectors,
#    headless Service, gRPC probes, the read-only ConfigMap of limit sets).
# 3. For the default manifests, a self-test: broken variants of them
#    (lint.py --mutations: a misspelt field, a wrong type, a missing required
#    field, a bad quantity, an unknown apiVersion, a selector that selects
#    nothing, a non-headless Service, ...) must each be rejected.
#
# Exits non-zero when any manifest is invalid (or a broken one is accepted).
# Needs Go (on PATH or in /usr/local/go/bin) and python3; PyYAML comes from
# Debian's python3-yaml when installed, otherwise from PyPI into a venv.
# What it fetches is kept under build/k8s-validate/ (kubeconform, the
# generated schemas; kubeconform's own sources in Go's module cache), so a
# second run is offline.
#
# Environment: JOINTLIMITS_KUBE_VERSIONS (default "1.30.14 1.37.3": the oldest
# release it is meant for and a current one), JOINTLIMITS_K8S_CACHE.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cache=${JOINTLIMITS_K8S_CACHE:-$root/build/k8s-validate}
versions=${JOINTLIMITS_KUBE_VERSIONS:-1.30.14 1.37.3}
mkdir -p "$cache"

self_test=0
if (($# == 0)); then
  set -- "$here"/*.yaml "$here"/monitoring/*.yaml
  self_test=1
fi
# files: every manifest (lint.py); api_files: those of the Kubernetes API
# (kubeconform), not the Prometheus Operator's monitoring/ CRD objects.
files=()
api_files=()
for f in "$@"; do
  abs="$(cd "$(dirname "$f")" && pwd)/$(basename "$f")"
  files+=("$abs")
  [[ $(basename "$(dirname "$abs")") == monitoring ]] || api_files+=("$abs")
done

passed=0
failed=0
ok() { passed=$((passed + 1)); echo "validate: ok: $*"; }
bad() { failed=$((failed + 1)); echo "validate: FAILED: $*" >&2; }
finish() {
  echo "validate: $passed passed, $failed failed"
  ((failed == 0))
  exit
}

# --- Go and kubeconform -----------------------------------------------------
GO=$(command -v go || true)
for g in /usr/local/go/bin/go /usr/lib/go/bin/go; do
  [[ -n $GO ]] && break
  [[ -x $g ]] && GO=$g
done
if [[ -z $GO ]]; then
  bad "no Go toolchain (go on PATH or /usr/local/go/bin): kubeconform is installed with go install"
  finish
fi
export GOTOOLCHAIN=local GOFLAGS=-buildvcs=false
gover=$("$GO" env GOVERSION | sed -E 's/^go([0-9]+)\.([0-9]+).*/\1 \2/')
read -r gomajor gominor <<<"$gover"
# The newest kubeconform whose go.mod this Go accepts.
if ((gomajor > 1 || gominor >= 26)); then kc_version=v0.8.0
elif ((gominor >= 24)); then kc_version=v0.7.0
elif ((gominor >= 22)); then kc_version=v0.6.7
elif ((gominor >= 21)); then kc_version=v0.6.4
else
  bad "$("$GO" version) is too old for kubeconform (Go 1.21 or newer)"
  finish
fi
kubeconform=$cache/kubeconform-$kc_version/kubeconform
if [[ ! -x $kubeconform ]]; then
  echo "validate: go install github.com/yannh/kubeconform/cmd/kubeconform@$kc_version" >&2
  (cd "$cache" && GOBIN=$cache/kubeconform-$kc_version \
    "$GO" install "github.com/yannh/kubeconform/cmd/kubeconform@$kc_version")
fi

# --- Python with PyYAML ---------------------------------------------------------
PY=python3
if ! python3 -c 'import yaml' 2>/dev/null; then
  PY=$cache/venv/bin/python
  if ! "$PY" -c 'import yaml' 2>/dev/null; then
    echo "validate: installing PyYAML into $cache/venv" >&2
    python3 -m venv "$cache/venv"
    "$PY" -m pip install -q --disable-pip-version-check 'PyYAML==6.0.3'
  fi
fi

# --- schemas per Kubernetes release -----------------------------------------------
converter_sum=$(sha256sum "$here/openapi2jsonschema.py" | cut -c1-16)
schema_dir() { echo "$cache/schemas-$1-$converter_sum"; }
for v in $versions; do
  dir=$(schema_dir "$v")
  [[ -f $dir/.done ]] && continue
  echo "validate: schemas of Kubernetes $v (go mod download k8s.io/kubernetes@v$v)" >&2
  # A module cache of its own (about 110 MB unpacked), dropped once the
  # schemas are made.
  tmp=$(mktemp -d "$cache/schemas.XXXXXX")
  moddir=$(cd "$cache" && GOMODCACHE=$tmp/gomodcache GOFLAGS="$GOFLAGS -modcacherw" \
    "$GO" mod download -json "k8s.io/kubernetes@v$v" |
    "$PY" -c 'import json, sys; print(json.load(sys.stdin)["Dir"])')
  "$PY" "$here/openapi2jsonschema.py" "$moddir/api/openapi-spec/swagger.json" "$tmp/schemas"
  touch "$tmp/schemas/.done"
  # Another run may have finished first: keep one.
  mv -T "$tmp/schemas" "$dir" 2>/dev/null || true
  rm -rf "$tmp"
done

conform() {  # conform VERSION FILE... (quiet unless it fails)
  "$kubeconform" -strict -summary \
    -schema-location "$(schema_dir "$1")/{{ .ResourceKind }}{{ .KindSuffix }}.json" "${@:2}"
}

# --- the manifests -------------------------------------------------------------
for v in $versions; do
  if out=$(conform "$v" "${api_files[@]}" 2>&1); then
    ok "kubeconform $kc_version -strict, Kubernetes $v: ${out##*Summary: }"
  else
    bad "kubeconform $kc_version -strict, Kubernetes $v:"
    echo "$out" >&2
  fi
done
if out=$("$PY" "$here/lint.py" "${files[@]}" 2>&1); then
  ok "$out"
else
  bad "lint.py:"
  echo "$out" >&2
fi

# --- self-test: every broken variant is rejected ---------------------------------
if ((self_test)); then
  mut=$(mktemp -d "$cache/mutations.XXXXXX")
  trap 'rm -rf "$mut"' EXIT
  v_new=${versions##* }
  while read -r case stage; do
    d=$mut/$case
    rc=0
    case $stage in
      kubeconform) conform "$v_new" "$d"/*.yaml >"$d.out" 2>&1 || rc=$? ;;
      lint) "$PY" "$here/lint.py" "$d"/*.yaml "$d"/monitoring/*.yaml >"$d.out" 2>&1 || rc=$? ;;
    esac
    if ((rc != 0)); then
      why=$(grep -v '^Summary' "$d.out" | head -1 | sed -e "s#$d/##g" -e 's/^lint: //' \
        -e 's/ is invalid: problem validating schema. Check JSON formatting: jsonschema validation failed with [^ ]* - / /' | cut -c1-140)
      ok "broken manifest '$case' rejected by $stage: $why"
    else
      bad "broken manifest '$case' ACCEPTED by $stage"
      cat "$d.out" >&2
    fi
  done < <("$PY" "$here/lint.py" --mutations "$mut" "${files[@]}")
fi
finish
