# jointlimits-server image. Build from the repository root (docker/build.sh,
# or `make image`):
#   docker build -f docker/Dockerfile -t jointlimits .
#
# Stage 1 builds jointlimits-server and the `jointlimits` CLI on debian:bookworm
# with the project's own install script; stage 2 is debian:bookworm-slim with
# only the shared libraries they link, a non-root user, the example limit sets
# as seed and the store in a volume.

ARG BUILD_IMAGE=debian:bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

# ---------------------------------------------------------------------------
FROM ${BUILD_IMAGE} AS build
SHELL ["/bin/bash", "-euo", "pipefail", "-c"]
ARG DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# The dependencies first, in their own layer: it only changes with the script.
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && apt-get clean && rm -rf /var/lib/apt/lists/*

COPY CMakeLists.txt CMakePresets.json ./
COPY core core
COPY motion motion
COPY fit fit
COPY proto proto
COPY wire wire
COPY server server
COPY client client

# Compile jobs (the hosts this is built on are small: keep it at 2 there).
ARG JOBS=2
# Baseline x86-64, never -march=native: the core compiles its kernel for every
# x86-64 target and picks SSE4, AVX2 or AVX-512 at run time on the host.
ARG BASELINE_FLAGS="-march=x86-64 -mtune=generic"
RUN cmake --preset release \
      -DJOINTLIMITS_BUILD_TESTS=OFF -DJOINTLIMITS_BUILD_BENCH=OFF \
      -DCMAKE_CXX_FLAGS="${BASELINE_FLAGS}" -DCMAKE_C_FLAGS="${BASELINE_FLAGS}" \
 && cmake --build build/release -j "${JOBS}" --target jointlimits-server jointlimits \
 && mkdir -p /out/bin \
 && cp build/release/server/jointlimits-server build/release/client/cpp/jointlimits /out/bin/ \
 && strip --strip-unneeded /out/bin/*

# The Debian packages that own every shared library the two binaries load
# (from ldd): the runtime stage installs them, beside install-deps.sh
# --runtime's list, so the image runs even if that list falls behind; the
# runtime stage's log says which ones the list lacks.
RUN for b in /out/bin/*; do ldd "$b"; done | awk '$2 == "=>" && $3 ~ /^\// { print $3 }' | sort -u \
      > /out/libs.txt; \
    while read -r lib; do \
      alt=$(echo "$lib" | sed -e 's,^/usr/lib/,/lib/,;t' -e 's,^/lib/,/usr/lib/,'); \
      { dpkg-query -S "$lib" 2>/dev/null || dpkg-query -S "$alt" 2>/dev/null \
        || { echo "no package owns $lib" >&2; exit 1; }; } | head -n1 | cut -d: -f1; \
    done < /out/libs.txt | sort -u > /out/runtime-packages.txt; \
    echo "runtime packages (from ldd): $(tr '\n' ' ' < /out/runtime-packages.txt)"

# ---------------------------------------------------------------------------
FROM ${RUNTIME_IMAGE} AS runtime
ARG DEBIAN_FRONTEND=noninteractive
COPY scripts/install-deps.sh /tmp/install-deps.sh
COPY --from=build /out/runtime-packages.txt /usr/share/jointlimits/runtime-packages.txt
RUN set -eu; \
    /tmp/install-deps.sh --runtime; \
    extra=""; \
    for p in $(cat /usr/share/jointlimits/runtime-packages.txt); do \
      dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || extra="$extra $p"; \
    done; \
    if [ -n "$extra" ]; then \
      echo "NOTE: scripts/install-deps.sh --runtime lacks:$extra (installed here)"; \
      echo $extra > /usr/share/jointlimits/runtime-packages-not-in-install-deps.txt; \
      apt-get update -qq && apt-get install -y -qq --no-install-recommends $extra; \
    fi; \
    apt-get clean; rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /var/log/apt /var/log/dpkg.log /tmp/install-deps.sh; \
    groupadd --system --gid 10001 jointlimits; \
    useradd --system --uid 10001 --gid 10001 --no-create-home \
      --home-dir /var/lib/jointlimits --shell /usr/sbin/nologin jointlimits; \
    install -d -o 10001 -g 10001 -m 0750 /var/lib/jointlimits

COPY --from=build /out/bin/jointlimits-server /out/bin/jointlimits /usr/local/bin/
COPY docker/healthcheck.sh /usr/local/bin/jointlimits-healthcheck
COPY examples/*.json /usr/share/jointlimits/examples/

# Every flag of the server has its environment variable; these are the image's
# defaults (override with -e, or append flags after the image name).
# JOINTLIMITS_PLAINTEXT: a container must listen on a non-loopback address,
# which the server serves in plaintext only when told so; who can reach the
# port is decided where it is published (-p 127.0.0.1:..., a Service). For
# TLS give JOINTLIMITS_TLS_CERT and JOINTLIMITS_TLS_KEY and set
# JOINTLIMITS_PLAINTEXT= (empty: --plaintext and --tls-cert exclude each other).
# JOINTLIMITS_METRICS_LISTEN: Prometheus scrapes the pod's address, so the
# metrics listen on every interface of the container (plaintext HTTP, no
# authentication: expose the port only to the scraper); `off` for none.
ENV JOINTLIMITS_LISTEN=0.0.0.0:50051 \
    JOINTLIMITS_METRICS_LISTEN=0.0.0.0:9464 \
    JOINTLIMITS_PLAINTEXT=true \
    JOINTLIMITS_DATA_DIR=/var/lib/jointlimits \
    JOINTLIMITS_SEED_DIR=/usr/share/jointlimits/examples \
    JOINTLIMITS_LOG_LEVEL=info
USER 10001:10001
WORKDIR /var/lib/jointlimits
VOLUME ["/var/lib/jointlimits"]
EXPOSE 50051 9464
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/jointlimits-healthcheck"]
# The server drains on SIGTERM (health NOT_SERVING, in-flight batches finish).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/jointlimits-server"]

LABEL org.opencontainers.image.title="jointlimits" \
      org.opencontainers.image.description="gRPC joint-constraint service: checks and clamps joint rotations against named limit sets"
