#!/usr/bin/env bash
# The lint phase (`make lint`, CI): fails on any finding in the files the
# project owns (generated code is not checked):
#   format  clang-format --dry-run --Werror on every tracked C++ file
#   tidy    clang-tidy (.clang-tidy) on every translation unit of the
#           project in BUILD's compile_commands.json (the fuzz targets' too:
#           outside the fuzz preset they build as a compile-only library),
#           JOBS at once; headers of the project through the TUs that
#           include them; a TU found clean before with the same input is not
#           checked again (TIDY_CACHE). TIDY_PATHS (folders) narrows it
#           while iterating: TIDY_PATHS=server scripts/lint.sh tidy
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
# The folders whose translation units clang-tidy checks: "." is the whole
# tree, what CI checks.
TIDY_PATHS=${TIDY_PATHS:-.}
# Where the keys of clean clang-tidy results are kept (scripts/tidy_keys.py:
# a TU whose preprocessed input, compile command, clang-tidy and .clang-tidy
# are all unchanged since a clean check is not checked again). Outside the
# checkout, so that a fresh clone on the same machine (CI) finds them.
TIDY_CACHE=${TIDY_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/jointlimits/clang-tidy}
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

# One TU: clang-tidy's output to $TIDY_OUT/PATH.log; a clean result's key
# into the cache. Exit 1 on a finding.
tidy_one() {  # KEY PATH
  local key=$1 tu=$2 log
  log=$TIDY_OUT/$(tr / _ <<<"$tu").log
  "$CLANG_TIDY" -p "$BUILD" --quiet --header-filter="$TIDY_HEADERS" "$tu" >"$log" 2>&1
  local rc=$?
  if [[ $rc -ne 0 ]] || grep -qE '(warning|error): .*\[[a-z0-9.,-]+\]$' "$log"; then
    return 1
  fi
  [[ $key == none ]] || touch "$TIDY_CACHE/$key"
}

step_tidy() {
  local db=$BUILD/compile_commands.json
  if [[ ! -f "$db" ]]; then
    echo "lint: tidy: no $db (configure and build first: make build)" >&2
    return 1
  fi
  local root
  root=$(pwd -P)
  # The project's headers are checked through the TUs that include them; the
  # generated ones in build/ are not.
  TIDY_HEADERS="^$root/(core|wire|server|client/cpp/(include|src|cli|tests)|tests|bench|fuzz|motion|fit)/"
  mkdir -p "$TIDY_CACHE" || return 1
  TIDY_OUT=$(mktemp -d)
  export CLANG_TIDY BUILD TIDY_CACHE TIDY_OUT TIDY_HEADERS
  export -f tidy_one
  # What a result depends on besides the TU's own input.
  # .clang-tidy's comment lines are left out: a reworded reason does not
  # make every translation unit cold.
  local salt=$TIDY_OUT/salt
  { "$CLANG_TIDY" --version; grep -v '^[[:space:]]*#' .clang-tidy; echo "${TIDY_HEADERS#"^$root"}"; } >"$salt"
  # The project's TUs that the build compiles, with their keys.
  local keys
  keys=$(python3 scripts/tidy_keys.py "$db" "$JOBS" "$salt" $TIDY_PATHS) || return 1
  local total todo
  total=$(grep -c . <<<"$keys")
  todo=$(while read -r key tu; do
    [[ -e "$TIDY_CACHE/$key" ]] || echo "$key $tu"
  done <<<"$keys")
  # One TU per clang-tidy process, JOBS at once; findings are warnings
  # promoted to errors by .clang-tidy's WarningsAsErrors.
  local rc=0
  if [[ -n "$todo" ]]; then
    xargs -P "$JOBS" -L 1 bash -c 'tidy_one "$0" "$1"' <<<"$todo" || rc=$?
  fi
  local checked findings
  checked=$(grep -c . <<<"$todo")
  findings=$(cat "$TIDY_OUT"/*.log 2>/dev/null | grep -cE '(warning|error): .*\[[a-z0-9.,-]+\]$' || true)
  if [[ $rc -ne 0 || "$findings" != 0 ]]; then
    cat "$TIDY_OUT"/*.log | grep -E -A3 '(warning|error): ' | head -200
    echo "lint: tidy: $findings findings in $total translation units under $TIDY_PATHS" >&2
    rm -rf "$TIDY_OUT"
    return 1
  fi
  rm -rf "$TIDY_OUT"
  echo "lint: tidy: $total translation units under $TIDY_PATHS clean ($checked checked, $((total - checked)) unchanged since a clean check)"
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
