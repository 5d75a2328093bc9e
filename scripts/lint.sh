#!/usr/bin/env bash
# The lint phase (`make lint`, CI): fails on any finding in the files the
# project owns (generated code is not checked):
#   format  clang-format --dry-run --Werror on every tracked C++ file
#   tidy    clang-tidy (.clang-tidy) on the project's translation units of
#           BUILD's compile_commands.json under TIDY_PATHS (folders; "." for
#           every one), JOBS at once; headers of the project through its
#           HeaderFilterRegex
#   buf     `buf lint` and `buf breaking` of proto/ (buf.yaml) against the
#           proto of the last release tag, BUF_AGAINST_TAG (v0.1.0)
# Prints each step's wall time. The tools come from scripts/install-deps.sh
# --lint (the Makefile's `lint` target runs it first).
#   BUILD=build/release JOBS=2 scripts/lint.sh [format|tidy|buf]...
set -uo pipefail
cd "$(dirname "$0")/.."

BUILD=${BUILD:-build/release}
JOBS=${JOBS:-2}
BUF=${BUF:-$(command -v buf || echo /usr/local/bin/buf)}
CLANG_TIDY=${CLANG_TIDY:-$(command -v clang-tidy || echo clang-tidy-14)}
BUF_AGAINST_TAG=${BUF_AGAINST_TAG:-v0.1.0}
# The folders clang-tidy holds clean so far; each folder joins when its
# findings are fixed (`TIDY_PATHS=. scripts/lint.sh tidy` lists them all).
TIDY_PATHS=${TIDY_PATHS:-wire}
# The commit the tag names: the fallback when a clone has no tags.
BUF_AGAINST_COMMIT=${BUF_AGAINST_COMMIT:-5135c13db27c8a3516ee89cdc6dea49aba76edf4}

steps=("$@")
((${#steps[@]})) || steps=(format tidy buf)
failed=0
timings=()

# The C++ files the project owns: every tracked .cc/.h (nothing generated is
# tracked; generated C++ lives in the build tree).
owned_cxx() { git ls-files '*.cc' '*.h'; }

step_format() {
  local bad
  bad=$(owned_cxx | xargs clang-format --dry-run --Werror 2>&1 | grep -c 'error:' || true)
  if [[ "$bad" != 0 ]]; then
    owned_cxx | xargs clang-format --dry-run --Werror 2>&1 | grep 'error:' | head -40
    echo "lint: format: $bad findings (make format fixes them)" >&2
    return 1
  fi
  echo "lint: format: $(owned_cxx | wc -l) files clean"
}

step_tidy() {
  local db=$BUILD/compile_commands.json
  if [[ ! -f "$db" ]]; then
    echo "lint: tidy: no $db (configure and build first: make build)" >&2
    return 1
  fi
  # The project's TUs that the build compiles (fuzz targets only build under
  # the fuzz preset, so they are not in a release database).
  local tus
  tus=$(python3 - "$db" $TIDY_PATHS <<'EOF'
import json, os, subprocess, sys
db = json.load(open(sys.argv[1]))
prefixes = [os.path.normpath(p) for p in sys.argv[2:]]
root = os.getcwd()
owned = set(subprocess.run(["git", "ls-files", "*.cc"], capture_output=True,
                           text=True, check=True).stdout.split())
seen = set()
for entry in db:
    path = os.path.relpath(os.path.join(entry["directory"], entry["file"]), root)
    wanted = any(p == "." or path == p or path.startswith(p + "/") for p in prefixes)
    if path in owned and wanted and path not in seen:
        seen.add(path)
        print(path)
EOF
)
  local out
  out=$(mktemp)
  # One TU per clang-tidy process, JOBS at once; findings are warnings
  # promoted to errors by .clang-tidy's WarningsAsErrors.
  local root
  root=$(pwd -P)
  printf '%s\n' $tus | xargs -P "$JOBS" -n 1 "$CLANG_TIDY" -p "$BUILD" --quiet \
    --header-filter="^$root/(core|wire|server|client/cpp/(include|src|cli|tests)|tests|bench|fuzz|motion|fit)/" \
    >"$out" 2>&1
  local rc=$?
  local findings
  findings=$(grep -cE '(warning|error): .*\[[a-z0-9.,-]+\]$' "$out" || true)
  if [[ $rc -ne 0 || "$findings" != 0 ]]; then
    grep -E -A3 '(warning|error): ' "$out" | head -200
    echo "lint: tidy: $findings findings in $(wc -w <<<"$tus") translation units" >&2
    rm -f "$out"
    return 1
  fi
  rm -f "$out"
  echo "lint: tidy: $(wc -w <<<"$tus") translation units clean"
}

step_buf() {
  if [[ ! -x "$BUF" ]]; then
    echo "lint: buf: $BUF not found (scripts/install-deps.sh --lint installs it)" >&2
    return 1
  fi
  "$BUF" lint || return 1
  local gitdir ref against
  gitdir=$(git rev-parse --git-common-dir)
  if git rev-parse -q --verify "refs/tags/$BUF_AGAINST_TAG" >/dev/null; then
    ref="tag=$BUF_AGAINST_TAG" against=$BUF_AGAINST_TAG
  elif git cat-file -e "$BUF_AGAINST_COMMIT^{commit}" 2>/dev/null; then
    echo "lint: buf: no tag $BUF_AGAINST_TAG in this clone; checking against its commit $BUF_AGAINST_COMMIT"
    ref="ref=$BUF_AGAINST_COMMIT" against=$BUF_AGAINST_COMMIT
  else
    echo "lint: buf: neither the tag $BUF_AGAINST_TAG nor its commit $BUF_AGAINST_COMMIT is in this clone (git fetch --tags)" >&2
    return 1
  fi
  "$BUF" breaking --against "$gitdir#$ref,subdir=proto" || return 1
  echo "lint: buf: lint clean, no breaking change against $against"
}

for step in "${steps[@]}"; do
  t0=$SECONDS
  rc=0
  case "$step" in
    format) step_format || rc=$? ;;
    tidy) step_tidy || rc=$? ;;
    buf) step_buf || rc=$? ;;
    *) echo "lint: unknown step $step (format, tidy, buf)" >&2; rc=2 ;;
  esac
  ((rc == 0)) || failed=1
  timings+=("$(printf '%-7s %4ds %s' "$step" $((SECONDS - t0)) "$([[ $rc == 0 ]] && echo ok || echo FAILED)")")
done
printf 'lint: %s\n' "${timings[@]}"
exit $failed
