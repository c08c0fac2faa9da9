# lodglobe server image. Build from the repository root:
#   podman build --format docker -f deploy/Dockerfile -t lodglobe .          (docker build works too)
# Stages:
#   build      debian:bookworm + deploy/install-deps.sh image-build; compiles the `lodglobe` target only
#   base       debian:bookworm-slim + the runtime libraries + the non-root user (shared by the next two)
#   builder    base + the data packages: `lodglobe build` for jobs (compose `build`, the k8s Job);
#              tag it with `--target builder -t lodglobe-builder`
#   hierarchy  builder running `lodglobe build` once: the default data set, baked into the image
#   runtime    base + the binary + that hierarchy in /data (+ the browser client when built): the default
# Build arguments (defaults: the ETOPO5 globe on the level-8 icosphere, as `make demo`):
#   DATA_GRID, DATA_LEVEL, DATA_ID (the file stem = the data set id), DATA_FLAGS (more build flags),
#   JOBS (compile jobs), WEB (auto|on|off: the browser client, see below).
# The deploy test uses DATA_GRID=...etopo20.cdf DATA_LEVEL=4 DATA_ID=etopo20-l4 (seconds, not minutes).
# Cache mounts (apt's .debs, ccache; not the lists: apt deletes files it does not know there) persist on the build machine across builds, so a warm
# rebuild after a source change recompiles only what changed and downloads nothing.

FROM debian:bookworm AS build
ARG JOBS=2
# auto: build the browser client when the tree has one (web/package.json, the `web` branch) - that
# needs emscripten and npm, so it is skipped otherwise; on: require it; off: never.
ARG WEB=auto
RUN --mount=type=bind,source=deploy/install-deps.sh,target=/tmp/install-deps.sh \
    --mount=type=cache,target=/var/cache/apt/archives,id=lodglobe-apt-archives,sharing=locked \
    bash /tmp/install-deps.sh image-build
# Only what CMake configures (tests/, web/ and deploy/ are add_subdirectory'd; only `lodglobe` is compiled),
# so a change to deploy/ or the docs does not invalidate the compile layer.
COPY CMakeLists.txt /src/
COPY codec /src/codec
COPY server /src/server
COPY tests /src/tests
COPY web /src/web
# deploy/ is add_subdirectory'd for its tests: its CMakeLists and the one file it configures, not the
# manifests and docs.
COPY deploy/CMakeLists.txt /src/deploy/
COPY deploy/tests/containers.conf /src/deploy/tests/
RUN --mount=type=bind,source=deploy/install-deps.sh,target=/tmp/install-deps.sh \
    --mount=type=cache,target=/var/cache/apt/archives,id=lodglobe-apt-archives,sharing=locked \
    --mount=type=cache,target=/root/.ccache,id=lodglobe-ccache \
    set -eu; \
    web=0; \
    case "$WEB" in on) web=1 ;; off) ;; auto) if [ -f /src/web/package.json ]; then web=1; fi ;; \
      *) echo "WEB must be auto, on or off" >&2; exit 2 ;; esac; \
    if [ "$web" = 1 ]; then \
      bash /tmp/install-deps.sh web; \
      command -v npm >/dev/null || apt-get install -y -qq --no-install-recommends npm; \
      (cd /src/web && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error); \
    fi; \
    cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLODGLOBE_BENCH=OFF >/dev/null; \
    cmake --build /build --target lodglobe -j "$JOBS"; \
    install -D -s /build/server/lodglobe /out/bin/lodglobe; \
    mkdir -p /out/web; \
    if [ "$web" = 1 ]; then \
      target="$(ninja -C /build -t targets all | sed -n 's/^\(web_dist\|web_client\): .*/\1/p' | head -1)"; \
      if [ -z "$target" ]; then echo "WEB=$WEB: no web_dist/web_client target in this tree" >&2; exit 1; fi; \
      cmake --build /build --target "$target" -j "$JOBS"; \
      cp -a /build/web/dist/. /out/web/; \
    fi; \
    ccache -s | sed -n 's/^ *\(Hits\|Misses\)/ccache: &/p'

FROM debian:bookworm-slim AS base
# The apt lists (~85 MB) are dropped in the same layer: the image never runs apt again.
# Cache mounts from here on are not sharing=locked: with podman 4.3's buildah, the first locked cache
# mount in a second stage hung the build (seen twice here). Stages run one at a time anyway.
RUN --mount=type=bind,source=deploy/install-deps.sh,target=/tmp/install-deps.sh \
    --mount=type=cache,target=/var/cache/apt/archives,id=lodglobe-apt-archives \
    bash /tmp/install-deps.sh runtime && rm -rf /var/lib/apt/lists/*
# A fixed uid/gid so that volume permissions and runAsUser (k8s) can name it.
RUN groupadd --system --gid 10001 lodglobe \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --no-create-home --shell /usr/sbin/nologin lodglobe
COPY --from=build /out/bin/lodglobe /usr/local/bin/lodglobe
# The runtime package list is complete or the image does not build.
RUN if ldd /usr/local/bin/lodglobe | grep 'not found'; then echo "install-deps.sh runtime misses a library" >&2; exit 1; fi

FROM base AS builder
RUN --mount=type=bind,source=deploy/install-deps.sh,target=/tmp/install-deps.sh \
    --mount=type=cache,target=/var/cache/apt/archives,id=lodglobe-apt-archives \
    bash /tmp/install-deps.sh data && rm -rf /var/lib/apt/lists/*
# /data owned by the user: an empty named volume mounted here is initialised from it (compose).
RUN install -d -o 10001 -g 10001 /data
USER 10001:10001
WORKDIR /data
ENTRYPOINT ["lodglobe"]
CMD ["--help"]

FROM builder AS hierarchy
ARG DATA_GRID=/usr/share/ferret-vis/data/etopo5.cdf:ROSE
ARG DATA_LEVEL=8
ARG DATA_ID=etopo5-l8
# The demo's method (Makefile, demo-data: the exact-L2 cost, K = 1), stored losslessly.
ARG DATA_FLAGS="--keep-isovalue 0 --locks tiered --unlock-below 2x --base-vertices 4000 --cost l2 --cost-refresh lazy --k 1"
USER root
# Same input, same bytes (server/README.md): the layer is rebuilt only when the binary or an argument changes.
RUN mkdir -p /out/data \
 && GLIBC_TUNABLES=glibc.malloc.hugetlb=1 lodglobe build --grid "$DATA_GRID" --icosphere "$DATA_LEVEL" $DATA_FLAGS --quiet --out "/out/data/$DATA_ID.lod" \
 && lodglobe info "/out/data/$DATA_ID.lod"

FROM base AS runtime
COPY --from=build /out/web/ /opt/lodglobe/web/
COPY --from=hierarchy /out/data/ /data/
COPY deploy/image/lodglobe-entrypoint deploy/image/lodglobe-healthcheck /usr/local/bin/
ENV LODGLOBE_DATA=/data \
    LODGLOBE_LISTEN=0.0.0.0:8080 \
    LODGLOBE_SHUTDOWN_TIMEOUT=5
# /data: the baked-in hierarchy; a named volume starts as a copy of it, a mounted one replaces it.
VOLUME /data
EXPOSE 8080
USER 10001:10001
# /healthz through bash's /dev/tcp: no curl in the image (HEALTHCHECK needs --format docker with podman).
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 CMD ["/usr/local/bin/lodglobe-healthcheck"]
ENTRYPOINT ["/usr/local/bin/lodglobe-entrypoint"]
