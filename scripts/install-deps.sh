#!/usr/bin/env bash
# The one install script: every package the project builds, tests and runs with,
# from Debian 12 (bookworm) / Ubuntu. Used by `make run`, `make test`, CI and the
# Docker build. Idempotent: installs only what is missing.
#   scripts/install-deps.sh          build + test dependencies
#   scripts/install-deps.sh --runtime  only the shared libraries the server needs
#   scripts/install-deps.sh --lint     also the lint phase's tools (`make lint`):
#                                      clang-tidy (Debian) and buf (Go module proxy)
set -euo pipefail
MODE="${1:-}"

BUILD_PKGS=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  clang clang-format libclang-rt-14-dev
  # The sanitizer and fuzz runs (scripts/sanitizers.sh, fuzz/run.sh; GCC's
  # ASan/UBSan/TSan runtimes come with build-essential's libgcc-12-dev):
  # libFuzzer is in libclang-rt-14-dev; llvm gives llvm-symbolizer, so that
  # fuzzer and sanitizer reports name functions and lines; util-linux has
  # setarch (TSan without ASLR), unshare and setpriv, mount mounts the tmpfs
  # and e2fsprogs has chattr for the store-fault tests (tests/reliability/).
  llvm util-linux mount e2fsprogs
  libgrpc++-dev libgrpc-dev protobuf-compiler protobuf-compiler-grpc libprotobuf-dev
  libabsl-dev libglm-dev libspdlog-dev libfmt-dev libgtest-dev libgmock-dev
  libbenchmark-dev libhwy-dev libcli11-dev nlohmann-json3-dev
  # The metrics endpoint (prometheus-cpp, on civetweb), and a real Prometheus
  # for the test that scrapes the server (tests/server/test_prometheus.py).
  prometheus-cpp-dev prometheus
  python3 python3-grpcio python3-protobuf python3-numpy python3-scipy python3-pytest
  python3-yaml python3-matplotlib openssl
  python3-venv python3-pip
  golang-go
)
# The lint phase (scripts/lint.sh): clang-format is above; clang-tidy 14.
LINT_PKGS=(clang-tidy)
# buf (lint and breaking-change checks of proto/), from the Go module proxy:
# `go install` with the machine's Go (buf v1.75.0 needs Go >= 1.26.7).
BUF_VERSION=v1.75.0
RUNTIME_PKGS=(
  libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libhwy1 libspdlog1.10 libfmt9
  libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1
  libc-ares2 libre2-9 libssl3 zlib1g ca-certificates
)

if [[ "${1:-}" == "--runtime" ]]; then
  PKGS=("${RUNTIME_PKGS[@]}")
elif [[ "${1:-}" == "--lint" ]]; then
  PKGS=("${BUILD_PKGS[@]}" "${LINT_PKGS[@]}")
else
  PKGS=("${BUILD_PKGS[@]}")
fi

missing=()
for p in "${PKGS[@]}"; do
  # golang-go: an existing Go toolchain (on PATH or in /usr/local/go) is as good.
  if [[ "$p" == golang-go ]] && { command -v go >/dev/null 2>&1 || [[ -x /usr/local/go/bin/go ]]; }; then
    continue
  fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

check_go() {
  # The Go client (client/go) needs Go >= 1.21 so that GOTOOLCHAIN can fetch the
  # toolchain its go.mod names from the Go module proxy; Debian 12's golang-go is
  # 1.19. Say so plainly rather than fail later.
  if [[ "$MODE" != "--runtime" ]]; then
    GO=$(command -v go || echo /usr/local/go/bin/go)
    if [[ -x "$GO" ]]; then
      minor=$("$GO" env GOVERSION 2>/dev/null | sed -E 's/^go1\.([0-9]+).*/\1/' || echo 0)
      if [[ "${minor:-0}" =~ ^[0-9]+$ ]] && ((minor < 21)); then
        echo "install-deps: warning: $("$GO" version) is too old for client/go (needs >= 1.21)" >&2
      fi
    fi
  fi
}

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

install_buf() {
  # Into /usr/local/bin (GOBIN), once per machine; a build cache of its own.
  local have
  have=$(/usr/local/bin/buf --version 2>/dev/null || true)
  [[ "v$have" == "$BUF_VERSION" ]] && return 0
  GO=$(command -v go || echo /usr/local/go/bin/go)
  echo "install-deps: installing buf $BUF_VERSION (go install, Go module proxy)" >&2
  local cache
  cache=$(mktemp -d)
  $SUDO env GOBIN=/usr/local/bin GOCACHE="$cache/cache" GOPATH="$cache/gopath" \
    GOFLAGS=-mod=mod "$GO" install "github.com/bufbuild/buf/cmd/buf@$BUF_VERSION"
  $SUDO rm -rf "$cache"
}

if ((${#missing[@]} > 0)); then
  echo "install-deps: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  # Debian's prometheus package starts its daemon when installed (on :9090);
  # the tests start Prometheus servers of their own, and a container build
  # has no init to start one: forbid service starts during this install, the
  # Debian way (policy-rc.d), unless a policy is there already.
  policy=/usr/sbin/policy-rc.d
  if [[ " ${missing[*]} " == *" prometheus "* && ! -e $policy ]]; then
    printf '#!/bin/sh\n# install-deps.sh: no service starts while it installs\nexit 101\n' |
      $SUDO tee "$policy" >/dev/null
    $SUDO chmod 755 "$policy"
    trap '$SUDO rm -f "$policy"' EXIT
  fi
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if [[ "$MODE" == "--lint" ]]; then install_buf; fi
check_go
