# Container-engine helpers shared by docker/build.sh and docker/test-image.sh
# (sourced, not run). Picks `docker` where a Docker engine answers and podman
# otherwise, and prepares podman on a host that has never run it:
#
#   engine_setup         sets the array ENGINE (e.g. `podman --runtime runc`)
#                        and ENGINE_KIND (docker | podman); installs podman,
#                        runc and debootstrap when missing; writes
#                        /etc/containers/containers.conf's default_ulimits = [].
#   engine_base_images   makes sure debian:bookworm and debian:bookworm-slim are
#                        there: pulled when a registry answers, otherwise built
#                        locally with debootstrap from the Debian mirror apt uses
#                        and imported under those names.
#
# Environment:
#   JOINTLIMITS_ENGINE=docker|podman   force an engine
#   JOINTLIMITS_DEBIAN_MIRROR=URL      mirror for debootstrap (default: apt's)
#   JOINTLIMITS_NO_PULL=1              do not try a registry for the base images

_jl_sudo() {
  if [[ $(id -u) -eq 0 ]]; then "$@"; else sudo "$@"; fi
}

_jl_log() { echo "engine: $*" >&2; }

_jl_apt_install() {
  _jl_log "installing $*"
  _jl_sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  _jl_sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

# A `docker` that is really podman (the podman-docker package) counts as podman:
# it needs the same host adjustments.
_jl_docker_answers() {
  command -v docker >/dev/null 2>&1 || return 1
  docker --version 2>/dev/null | grep -qi podman && return 1
  docker info >/dev/null 2>&1
}

# /etc/containers/containers.conf must set default_ulimits = [] on this kind
# of host (podman's default nofile/nproc ulimits cannot be applied here).
_jl_podman_conf() {
  local conf=/etc/containers/containers.conf
  if [[ -f $conf ]] && grep -Eq '^[[:space:]]*default_ulimits[[:space:]]*=' "$conf"; then
    return 0
  fi
  _jl_log "writing default_ulimits = [] into $conf"
  _jl_sudo mkdir -p /etc/containers
  if [[ -f $conf ]] && grep -Eq '^[[:space:]]*\[containers\]' "$conf"; then
    _jl_sudo sed -i '0,/^[[:space:]]*\[containers\]/s//[containers]\ndefault_ulimits = []/' "$conf"
  else
    printf '[containers]\ndefault_ulimits = []\n' | _jl_sudo tee -a "$conf" >/dev/null
  fi
}

engine_setup() {
  local want=${JOINTLIMITS_ENGINE:-}
  if [[ -z $want ]]; then
    if _jl_docker_answers; then want=docker; else want=podman; fi
  fi
  case $want in
    docker)
      ENGINE=(docker)
      ENGINE_KIND=docker
      ;;
    podman)
      local need=()
      command -v podman >/dev/null 2>&1 || need+=(podman)
      command -v runc >/dev/null 2>&1 || need+=(runc)
      command -v debootstrap >/dev/null 2>&1 || need+=(debootstrap)
      if ((${#need[@]})); then _jl_apt_install "${need[@]}"; fi
      _jl_podman_conf
      ENGINE=(podman --runtime runc)
      ENGINE_KIND=podman
      ;;
    *)
      _jl_log "JOINTLIMITS_ENGINE must be docker or podman, not '$want'"
      return 2
      ;;
  esac
  _jl_log "using ${ENGINE[*]}"
}

engine_image_exists() {
  "${ENGINE[@]}" image inspect "$1" >/dev/null 2>&1
}

# The Debian mirror apt uses on this host (one-line or deb822 sources), else
# deb.debian.org. $1: "main" or "security".
_jl_debian_mirror() {
  local which=$1
  if [[ $which == main && -n ${JOINTLIMITS_DEBIAN_MIRROR:-} ]]; then
    echo "$JOINTLIMITS_DEBIAN_MIRROR"
    return
  fi
  local found
  found=$(
    {
      cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
        awk '$1 == "deb" { i = 2; if ($i ~ /^\[/) { while ($i !~ /\]$/) i++; i++ }
                           print $i, $(i + 1) }'
      for f in /etc/apt/sources.list.d/*.sources; do
        [[ -f $f ]] || continue
        awk 'function flush() { if (u != "") { n = split(s, a, " "); for (k = 1; k <= n; k++) print u, a[k] } u = ""; s = "" }
             /^[[:space:]]*$/ { flush(); next }
             /^URIs:/ { u = $2 } /^Suites:/ { $1 = ""; s = $0 }
             END { flush() }' "$f"
      done
    } | awk -v w="$which" '
          w == "main" && $2 == "bookworm" { print $1; exit }
          w == "security" && $2 == "bookworm-security" { print $1; exit }'
  )
  if [[ -n $found ]]; then
    echo "${found%/}"
  elif [[ $which == main ]]; then
    echo http://deb.debian.org/debian
  else
    echo http://deb.debian.org/debian-security
  fi
}

# Builds a Debian 12 rootfs with debootstrap and imports it as
# docker.io/library/debian:bookworm, and a copy with the slim image's dpkg
# excludes (no docs, man pages, locales) as debian:bookworm-slim; only the
# names given in "$@".
_jl_make_base_images() {
  local mirror security dir
  mirror=$(_jl_debian_mirror main)
  security=$(_jl_debian_mirror security)
  command -v debootstrap >/dev/null 2>&1 || _jl_apt_install debootstrap
  local keyring=()
  if [[ -f /usr/share/keyrings/debian-archive-keyring.gpg ]]; then
    keyring=(--keyring=/usr/share/keyrings/debian-archive-keyring.gpg)
  fi
  dir=$(mktemp -d /var/tmp/jointlimits-rootfs.XXXXXX)
  _jl_log "debootstrap --variant=minbase bookworm from $mirror (a few minutes)"
  if ! _jl_sudo debootstrap --variant=minbase "${keyring[@]}" bookworm "$dir/rootfs" "$mirror" \
      >"$dir/debootstrap.log" 2>&1; then
    tail -30 "$dir/debootstrap.log" >&2
    _jl_sudo rm -rf "$dir"
    return 1
  fi
  local r=$dir/rootfs
  # The official images' apt sources (main, updates, security) and no host
  # leftovers; the engine provides resolv.conf and hostname.
  _jl_sudo rm -f "$r/etc/apt/sources.list" "$r/etc/resolv.conf" "$r/etc/hostname"
  _jl_sudo tee "$r/etc/apt/sources.list.d/debian.sources" >/dev/null <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  _jl_sudo sh -c "rm -rf '$r'/var/cache/apt/archives/*.deb '$r'/var/cache/apt/*.bin \
                         '$r'/var/lib/apt/lists/* '$r'/var/log/*.log '$r'/tmp/*"
  local want_full=0 want_slim=0 name
  for name in "$@"; do
    case $name in
      debian:bookworm) want_full=1 ;;
      debian:bookworm-slim) want_slim=1 ;;
    esac
  done
  # Imported under the names a pull would give; `FROM debian:bookworm`
  # resolves to them locally in docker and in podman.
  if ((want_full)); then
    _jl_log "importing docker.io/library/debian:bookworm"
    _jl_sudo tar -C "$r" -c . | "${ENGINE[@]}" import - docker.io/library/debian:bookworm >/dev/null
  fi
  if ((want_slim)); then
    # The slim variant: what debian:bookworm-slim leaves out, the same way
    # (dpkg path excludes, so later installs leave them out too).
    _jl_sudo tee "$r/etc/dpkg/dpkg.cfg.d/docker" >/dev/null <<'EOF2'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
EOF2
    _jl_sudo sh -c "cd '$r' && find usr/share/doc -mindepth 1 ! -name copyright ! -type d -delete &&
                    find usr/share/doc -mindepth 1 -type d -empty -delete &&
                    rm -rf usr/share/man/* usr/share/groff/* usr/share/info/* usr/share/lintian/* usr/share/linda/* &&
                    find usr/share/locale -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} +"
    _jl_log "importing docker.io/library/debian:bookworm-slim"
    _jl_sudo tar -C "$r" -c . | "${ENGINE[@]}" import - docker.io/library/debian:bookworm-slim >/dev/null
  fi
  _jl_sudo rm -rf "$dir"
}

engine_base_images() {
  local missing=() img
  for img in debian:bookworm debian:bookworm-slim; do
    engine_image_exists "$img" && continue
    if [[ -z ${JOINTLIMITS_NO_PULL:-} ]]; then
      _jl_log "pulling docker.io/library/$img"
      if timeout 120 "${ENGINE[@]}" pull -q "docker.io/library/$img" >/dev/null 2>&1; then
        continue
      fi
      _jl_log "no registry answers for $img; it will be built with debootstrap"
    fi
    missing+=("$img")
  done
  if ((${#missing[@]})); then
    _jl_make_base_images "${missing[@]}"
  fi
}
