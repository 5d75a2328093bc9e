#!/usr/bin/env bash
# Builds the jointlimits image (docker/Dockerfile) with `docker` where a Docker
# engine answers, and with podman otherwise (installing podman, runc and
# debootstrap and making the Debian base images locally when no registry
# answers; see docker/engine.sh).
#
#   docker/build.sh [--tag NAME] [--jobs N] [-- EXTRA BUILD ARGS...]
#
# NAME defaults to $JOINTLIMITS_IMAGE or jointlimits:latest; N (compile jobs
# inside the build) to $JOBS or 2.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=docker/engine.sh
source docker/engine.sh

tag=${JOINTLIMITS_IMAGE:-jointlimits:latest}
jobs=${JOBS:-2}
extra=()
while (($#)); do
  case $1 in
    --tag) tag=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "build.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done

engine_setup
engine_base_images

args=(build --network host -f docker/Dockerfile -t "$tag" --build-arg "JOBS=$jobs")
if [[ $ENGINE_KIND == podman ]]; then
  # The docker image format keeps HEALTHCHECK (OCI has no such field).
  args+=(--format docker)
fi
echo "build.sh: ${ENGINE[*]} ${args[*]} ${extra[*]} ." >&2
start=$SECONDS
"${ENGINE[@]}" "${args[@]}" "${extra[@]}" .
size=$("${ENGINE[@]}" image inspect --format '{{.Size}}' "$tag")
echo "build.sh: built $tag in $((SECONDS - start)) s, $((size / 1000000)) MB ($size bytes)" >&2
