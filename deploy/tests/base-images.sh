#!/usr/bin/env bash
# Makes the two base images the Dockerfile starts FROM without any container registry (this machine
# reaches only Debian's apt mirrors): one `debootstrap --variant=minbase bookworm` tree, imported as
#   debian:bookworm       the build stage (minbase, like the official image: apt, no compiler yet)
#   debian:bookworm-slim  the runtime stages (the same tree without docs, man pages and locales, and a
#                         dpkg filter that keeps them out of later installs, as the official slim does)
# Idempotent and cached: images already in podman's storage are kept; the root file system tarballs
# stay in $CACHE (default /var/cache/lodglobe) so a wiped podman store re-imports without a download.
#   base-images.sh [--force]   (root; needs debootstrap and podman: deploy/install-deps.sh test)
set -euo pipefail
CACHE="${LODGLOBE_CACHE:-/var/cache/lodglobe}"
MIRROR="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
SUITE=bookworm
force=0; [ "${1:-}" = --force ] && force=1

have() { podman image exists "$1"; }
if [ "$force" = 0 ] && have "debian:$SUITE" && have "debian:$SUITE-slim"; then
  echo "base-images: debian:$SUITE and debian:$SUITE-slim present"; exit 0
fi
mkdir -p "$CACHE"
full="$CACHE/debian-$SUITE-minbase.tar"
slim="$CACHE/debian-$SUITE-slim.tar"

if [ "$force" = 1 ] || [ ! -s "$full" ] || [ ! -s "$slim" ]; then
  root="$(mktemp -d "$CACHE/rootfs.XXXXXX")"
  trap 'rm -rf "$root"' EXIT
  echo "base-images: debootstrap --variant=minbase $SUITE ($MIRROR)"
  # The .debs are kept in $CACHE/debs so a rebuild of the tarballs downloads nothing.
  mkdir -p "$CACHE/debs"
  debootstrap --variant=minbase --cache-dir="$CACHE/debs" "$SUITE" "$root" "$MIRROR" >"$CACHE/debootstrap.log" 2>&1 ||
    { tail -20 "$CACHE/debootstrap.log"; exit 1; }
  # As the official images: updates and security beside the release.
  cat >"$root/etc/apt/sources.list" <<SRC
deb $MIRROR $SUITE main
deb $MIRROR $SUITE-updates main
deb http://deb.debian.org/debian-security $SUITE-security main
SRC
  chroot "$root" apt-get clean
  rm -rf "$root"/var/lib/apt/lists/* "$root"/var/log/*.log "$root"/var/cache/debconf/*-old
  tar --numeric-owner -C "$root" -cf "$full.tmp" . && mv "$full.tmp" "$full"
  # slim: no documentation, man pages or locales now or in later apt installs.
  cat >"$root/etc/dpkg/dpkg.cfg.d/docker-slim" <<'CFG'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/locale/*
CFG
  find "$root/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
  find "$root/usr/share/doc" -mindepth 1 -type d -empty -delete
  rm -rf "$root"/usr/share/man/* "$root"/usr/share/info/* "$root"/usr/share/locale/* "$root"/usr/share/groff/* "$root"/usr/share/lintian/*
  tar --numeric-owner -C "$root" -cf "$slim.tmp" . && mv "$slim.tmp" "$slim"
fi

# Image config the Dockerfile relies on: a PATH and a shell (an imported tarball has no config).
for pair in "$full:debian:$SUITE" "$slim:debian:$SUITE-slim"; do
  tarball="${pair%%:*}"; tag="${pair#*:}"
  podman import --change 'CMD ["bash"]' --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    "$tarball" "$tag" >/dev/null
  echo "base-images: $tag <- $tarball ($(du -h "$tarball" | cut -f1))"
done
