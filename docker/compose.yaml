# One jointlimits-server on this machine: gRPC on 127.0.0.1:50051 only, the
# store in the named volume `store` (kept across `down`/`up`; `down -v` drops
# it), seeded with the example limit sets on first start.
#
#   docker compose -f docker/compose.yaml up -d --build
#   build/release/client/cpp/jointlimits health      # or grpcurl -plaintext 127.0.0.1:50051 list
#   docker compose -f docker/compose.yaml down
#
# (podman: podman-compose, or `podman compose`, with the same file; build the
# image first with docker/build.sh, which makes the base images locally when
# no registry answers.)
name: jointlimits

services:
  server:
    image: ${JOINTLIMITS_IMAGE:-jointlimits:latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      network: host
    ports:
      # Loopback only: the service has no authentication.
      - "127.0.0.1:${JOINTLIMITS_PORT:-50051}:50051"
    volumes:
      - store:/var/lib/jointlimits
    environment:
      JOINTLIMITS_LOG_LEVEL: ${JOINTLIMITS_LOG_LEVEL:-info}
    # The image's HEALTHCHECK (`jointlimits health` against the server) holds.
    restart: unless-stopped
    # SIGTERM drains (health NOT_SERVING, in-flight batches finish, at most
    # --shutdown-timeout-s, 5 s); then the engine would SIGKILL.
    stop_grace_period: 20s
    read_only: true
    tmpfs:
      - /tmp
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true

volumes:
  store: {}
