#!/usr/bin/env bash
# Regenerates the committed Go stubs of the wire contract
# (proto/jointlimits/v1/jointlimits.proto) into client/go/jointlimitsv1/.
#
# Needs protoc (Debian: protobuf-compiler) and Go; installs the pinned
# protoc-gen-go and protoc-gen-go-grpc from the Go module proxy into a
# temporary GOBIN (nothing is installed system-wide). Run from anywhere:
#   client/go/regen.sh
set -euo pipefail

PROTOC_GEN_GO_VERSION=v1.36.12       # google.golang.org/protobuf, as in go.mod
PROTOC_GEN_GO_GRPC_VERSION=v1.6.2    # google.golang.org/grpc/cmd/protoc-gen-go-grpc

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
module=$(cd "$here" && go list -m)
pkg="$module/jointlimitsv1"
proto=jointlimits/v1/jointlimits.proto

PROTOC=${PROTOC:-protoc}
command -v "$PROTOC" >/dev/null || { echo "regen.sh: protoc not found (apt-get install protobuf-compiler)" >&2; exit 1; }

gobin=$(mktemp -d)
trap 'rm -rf "$gobin"' EXIT
GOBIN="$gobin" GOFLAGS=-mod=mod go install "google.golang.org/protobuf/cmd/protoc-gen-go@$PROTOC_GEN_GO_VERSION"
GOBIN="$gobin" GOFLAGS=-mod=mod go install "google.golang.org/grpc/cmd/protoc-gen-go-grpc@$PROTOC_GEN_GO_GRPC_VERSION"

out=$(mktemp -d)
trap 'rm -rf "$gobin" "$out"' EXIT
# The .proto has no go_package option (it is shared by every language): the
# import path is given here with M.
"$PROTOC" -I "$root/proto" \
  --plugin=protoc-gen-go="$gobin/protoc-gen-go" \
  --plugin=protoc-gen-go-grpc="$gobin/protoc-gen-go-grpc" \
  --go_out="$out" --go_opt=paths=source_relative --go_opt="M$proto=$pkg;jointlimitsv1" \
  --go-grpc_out="$out" --go-grpc_opt=paths=source_relative --go-grpc_opt="M$proto=$pkg;jointlimitsv1" \
  "$root/proto/$proto"

mkdir -p "$here/jointlimitsv1"
cp "$out/jointlimits/v1/jointlimits.pb.go" "$out/jointlimits/v1/jointlimits_grpc.pb.go" "$here/jointlimitsv1/"
echo "regen.sh: wrote $here/jointlimitsv1/jointlimits.pb.go and jointlimits_grpc.pb.go"
