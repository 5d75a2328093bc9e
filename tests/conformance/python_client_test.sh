#!/usr/bin/env bash
# ctest client.python: installs client/python into a fresh venv in the build
# dir with pip, then runs its pytest suite against a real server.
#   python_client_test.sh PYTHON3 SOURCE_DIR WORK_DIR SERVER_BIN
# The venv sees Debian's site packages (grpcio, protobuf, numpy, pytest,
# matplotlib for the plot extra, setuptools, wheel: scripts/install-deps.sh),
# so pip needs no network: it
# installs with --no-index --no-build-isolation and fails if a dependency in
# pyproject.toml is not met. pip builds in the source tree, so it installs
# from a copy of client/python in WORK_DIR (the same files), which keeps the
# work tree clean and lets several build dirs run this at once.
set -euo pipefail
python3=$1 src=$(realpath "$2") work=$(realpath -m "$3") server=$(realpath "$4")

rm -rf "$work"
mkdir -p "$work"
cp -r "$src/client/python" "$work/pkg"
rm -rf "$work/pkg/build" "$work/pkg"/src/*.egg-info

"$python3" -m venv --system-site-packages "$work/venv"
py=$work/venv/bin/python
"$py" -m pip install --quiet --no-index --no-build-isolation "$work/pkg[plot]"

# The tests must import the installed package, not a source tree.
where=$(cd "$work" && "$py" -c 'import jointlimits, os; print(os.path.dirname(jointlimits.__file__))')
case "$where" in
  "$work/venv/"*) echo "jointlimits installed in $where" ;;
  *) echo "jointlimits imported from $where, not the venv" >&2; exit 1 ;;
esac

cd "$work"
export JOINTLIMITS_SERVER=$server
export JOINTLIMITS_VECTORS_DIR=$src/tests/vectors
export JOINTLIMITS_SOURCE_DIR=$src  # tests/server/jltls.py: the test PKI
export PYTHONDONTWRITEBYTECODE=1
exec "$py" -m pytest -q -p no:cacheprovider --basetemp="$work/pytest" \
  --rootdir="$src/client/python" "$src/client/python/tests"
