#!/bin/sh
# ctest's entry point for the Go client's tests (client/CMakeLists.txt):
#   run_tests.sh GO CACHE_DIR
# runs `GO test -count=1 ./...` in client/go. JOINTLIMITS_SERVER (the server
# binary) comes from ctest. Go keeps its module and build caches under $HOME;
# without a HOME they go under CACHE_DIR instead.
set -eu
go_bin=${1:-go}
cache_dir=${2:-}
cd "$(dirname "$0")"
if [ -z "${HOME:-}" ] && [ -n "$cache_dir" ]; then
  export GOPATH="$cache_dir/gopath" GOCACHE="$cache_dir/gocache"
fi
exec "$go_bin" test -count=1 ./...
