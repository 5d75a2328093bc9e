#!/bin/sh
# The image's HEALTHCHECK: a grpc.health.v1 check of the server in this
# container through the CLI (`jointlimits health`). The address is the one the
# server listens on (JOINTLIMITS_LISTEN), with a wildcard host (0.0.0.0, [::],
# none) replaced by loopback. Exit 0 when SERVING, 1 otherwise (what a
# HEALTHCHECK must return; the CLI's own codes say why, on stderr).
listen=${JOINTLIMITS_LISTEN:-0.0.0.0:50051}
port=${listen##*:}
host=${listen%:*}
case $host in
  "" | 0.0.0.0 | "[::]" | "::" | "[::0]" | "*") host=127.0.0.1 ;;
esac
/usr/local/bin/jointlimits --addr "$host:$port" --timeout "${JOINTLIMITS_HEALTH_TIMEOUT_S:-3}" health || exit 1
