"""Generated protobuf and gRPC stubs of jointlimits.v1 (see regen.sh)."""
