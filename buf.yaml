# buf (lint and breaking-change checks of the wire contract): `make lint`,
# scripts/lint.sh. The module is proto/; breaking changes are checked against
# the proto of the last release tag.
version: v2
modules:
  - path: proto
    excludes:
      # The standard gRPC health protocol, written out with gRPC's own names
      # (Debian ships no health.proto): not ours to rename.
      - proto/grpc
lint:
  use:
    - STANDARD
  except:
    # jointlimits.v1's service, request and response names were published
    # with v0.1.0 and the clients of three languages call them; renaming them
    # would break every client (and `buf breaking`). A v2 package follows
    # these rules.
    - SERVICE_SUFFIX
    - RPC_REQUEST_STANDARD_NAME
    - RPC_RESPONSE_STANDARD_NAME
    - RPC_REQUEST_RESPONSE_UNIQUE
  # Other exceptions stand beside the element, with their reason, as
  # `buf:lint:ignore RULE` comments in the proto.
  disallow_comment_ignores: false
breaking:
  use:
    # The strictest set: wire, JSON and generated-code compatibility (a
    # renumbered, retyped or renamed field fails).
    - FILE
