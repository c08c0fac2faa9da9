# lodglobe with compose (docker compose, podman-compose >= 1.0.6 for the depends_on condition):
#   docker compose -f deploy/compose.yaml up -d          then http://localhost:8080/
# `build` runs once (the builder stage: lodglobe + Debian's data packages) and writes every data
# set into the shared volume; `server` starts only after it has exited 0 and mounts it read-only.
# Add a data set: a line in the build command's list, then `docker compose up -d --force-recreate`.
name: lodglobe

x-image-build: &image-build
  context: ..
  dockerfile: deploy/Dockerfile

services:
  build:
    image: localhost/lodglobe-builder:latest
    build:
      <<: *image-build
      target: builder
    restart: "no"
    entrypoint: ["/bin/bash", "-c"]
    # One `lodglobe build` per data set, skipped when its file exists; written under a temporary
    # name and renamed, so a server never sees half a file.
    command:
      - |
        set -euo pipefail
        build() {
          local id="$$1"; shift
          if [ -s "/data/$$id.lod" ]; then echo "$$id: present, kept"; return; fi
          lodglobe build "$$@" --name "$$id" --quiet --out "/data/.$$id.tmp"
          mv "/data/.$$id.tmp" "/data/$$id.lod"
          echo "$$id: built"
        }
        build etopo5-l8 --grid /usr/share/ferret-vis/data/etopo5.cdf:ROSE --icosphere 8 --keep-isovalue 0 --locks tiered --unlock-below 2x --base-vertices 4000 --cost l2 --cost-refresh lazy --k 1
        build sst-coads-jul-l6 --grid /usr/share/ferret-vis/data/coads_climatology.cdf:SST:6 --icosphere 6 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
        build geoid-egm96-l7 --grid /usr/share/proj/egm96_15.gtx --icosphere 7 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
    volumes:
      - data:/data

  server:
    image: localhost/lodglobe:latest
    build:
      <<: *image-build
    depends_on:
      build:
        condition: service_completed_successfully
    environment:
      LODGLOBE_DATA: /data
      LODGLOBE_LISTEN: 0.0.0.0:8080
      LODGLOBE_SHUTDOWN_TIMEOUT: "10"
    ports:
      - "8080:8080"
    volumes:
      - data:/data:ro
    read_only: true
    # compose's default stop grace is 10 s: the shutdown deadline plus a margin.
    stop_grace_period: 15s
    ulimits:
      nofile: { soft: 8192, hard: 8192 }
    restart: unless-stopped

volumes:
  # Created empty for `build` (an empty named volume is filled from the image's /data first: the
  # builder image has an empty /data owned by its user, so the job can write to it).
  data: {}
