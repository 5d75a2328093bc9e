#!/bin/sh
# Regenerates the committed gRPC stubs under src/jointlimits/v1/ from the wire
# contract proto/jointlimits/v1/jointlimits.proto (run after changing it).
# Needs Debian's protobuf-compiler (protoc 3.21) and protobuf-compiler-grpc
# (grpc_python_plugin 1.51); their output runs on grpcio >= 1.51 and
# protobuf >= 4.21, < 5.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
proto_root=$here/../../proto
out=$here/src
protoc=${PROTOC:-/usr/bin/protoc}
plugin=${GRPC_PYTHON_PLUGIN:-/usr/bin/grpc_python_plugin}
"$protoc" -I "$proto_root" \
  --python_out="$out" --pyi_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc="$plugin" \
  jointlimits/v1/jointlimits.proto
echo "regenerated $out/jointlimits/v1/jointlimits_pb2{.py,.pyi,_grpc.py}"
