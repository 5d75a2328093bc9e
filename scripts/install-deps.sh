#!/usr/bin/env bash
# The one install script: every package the project builds, tests and runs with,
# from Debian 12 (bookworm) / Ubuntu. Used by `make run`, `make test`, CI and the
# Docker build. Idempotent: installs only what is missing.
#   scripts/install-deps.sh          build + test dependencies
#   scripts/install-deps.sh --runtime  only the shared libraries the server needs
set -euo pipefail

BUILD_PKGS=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  clang clang-format libclang-rt-14-dev
  libgrpc++-dev libgrpc-dev protobuf-compiler protobuf-compiler-grpc libprotobuf-dev
  libabsl-dev libglm-dev libspdlog-dev libfmt-dev libgtest-dev libgmock-dev
  libbenchmark-dev libhwy-dev libcli11-dev nlohmann-json3-dev
  python3 python3-grpcio python3-protobuf python3-numpy python3-scipy python3-pytest
  python3-venv python3-pip
  golang-go
)
RUNTIME_PKGS=(
  libgrpc++1.51 libgrpc29 libprotobuf32 libhwy1 libspdlog1.10 libfmt9 ca-certificates
)

if [[ "${1:-}" == "--runtime" ]]; then
  PKGS=("${RUNTIME_PKGS[@]}")
else
  PKGS=("${BUILD_PKGS[@]}")
fi

missing=()
for p in "${PKGS[@]}"; do
  # golang-go: an existing Go toolchain on PATH is as good.
  if [[ "$p" == golang-go ]] && command -v go >/dev/null 2>&1; then continue; fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
