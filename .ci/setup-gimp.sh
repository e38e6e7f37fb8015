#!/usr/bin/env bash
# Real GIMP 3 for the GIMP plug-in tests (tests/gimp).
#
# GIMP 3.0 is not in Debian 12, so it runs headless in a Debian trixie chroot, cached outside
# the repo at $POSECORE_GIMP_CHROOT (default /var/cache/posecore/gimp-trixie):
#   - trixie minbase + gimp, python3-gi, gir1.2-gimp-3.0 (GIMP's own Python is trixie's 3.13),
#     and for the dialog tests xvfb, xdotool, x11-utils and python3-gi-cairo (the preview);
#   - /opt/posecore-venv: a venv of that Python 3.13 with posecore's dependencies from PyPI;
#   - /opt/posecore-src: a copy of this repo's posecore (editable-installed in that venv).
# The plug-in calls the engine in that venv as a worker process (python -m posecore.service), with
# pixels in shared memory: /dev (with /dev/shm) is bind-mounted into every chroot run.
#
# Idempotent: builds the chroot from scratch when absent (~2 min), and when present only
# re-copies the posecore source (and re-installs when pyproject.toml changed), a few seconds.
#   .ci/setup-gimp.sh           build if needed + sync posecore
#   .ci/setup-gimp.sh --sync    only sync posecore into an existing chroot
# Every chroot command runs in a private mount namespace (unshare), so /proc and /dev mounts
# vanish when it ends: nothing to clean up, even after a crash.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
root="${POSECORE_GIMP_CHROOT:-/var/cache/posecore/gimp-trixie}"
mirror="${POSECORE_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
layout=2   # bump when the chroot's package set changes: forces a rebuild
# gimp-3.0 (the GUI) runs under Xvfb for the dialog tests, driven by xdotool; the dialog draws
# its preview with cairo (python3-gi-cairo); xprop/xwininfo (x11-utils) find its windows
packages="gimp python3-gi python3-gi-cairo gir1.2-gimp-3.0 python3-numpy python3-venv ca-certificates
  xvfb xdotool x11-utils"

log() { echo "setup-gimp: $*" >&2; }

# run a command inside chroot $1 with /proc, /dev, /dev/pts, /sys and /tmp mounted (private ns)
in_chroot() {
  local dir="$1"; shift
  unshare --mount --propagation private -- bash -c '
    set -e; d="$1"; shift
    mount -t proc proc "$d/proc"
    mount --rbind /dev "$d/dev"
    mount -t sysfs sysfs "$d/sys" 2>/dev/null || true
    mount -t tmpfs tmpfs "$d/tmp"
    exec chroot "$d" /usr/bin/env -i PATH=/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin \
      HOME=/root LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"
  ' in_chroot "$dir" "$@"
}

if [ "$(id -u)" != 0 ]; then
  log "needs root (debootstrap, chroot); skipping — the GIMP tests will be skipped"
  exit 0
fi

# the host's extra CAs (e.g. a TLS-intercepting proxy) must be trusted in the chroot for pip
trust_host_cas() {
  local dir="$1"
  if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
    mkdir -p "$dir/usr/local/share/ca-certificates"
    cp /usr/local/share/ca-certificates/*.crt "$dir/usr/local/share/ca-certificates/"
    in_chroot "$dir" update-ca-certificates >/dev/null 2>&1 || true
  fi
  cp /etc/resolv.conf "$dir/etc/resolv.conf" 2>/dev/null || true
}

build_chroot() {
  # stages leave stamps in the build dir, so an interrupted build resumes where it stopped
  local tmp="$root.build"
  log "building $root (trixie + GIMP 3; takes a couple of minutes)"
  if ! command -v debootstrap >/dev/null; then
    apt-get install -y -q debootstrap >/dev/null </dev/null \
      || { apt-get update -q >/dev/null </dev/null && apt-get install -y -q debootstrap >/dev/null </dev/null; }
  fi
  mkdir -p "$(dirname "$root")"
  if [ ! -f "$tmp/.stage-debootstrap" ]; then
    rm -rf "$tmp"
    debootstrap --variant=minbase trixie "$tmp" "$mirror" >"$root.debootstrap.log" 2>&1 \
      || { tail -20 "$root.debootstrap.log" >&2; exit 1; }
    touch "$tmp/.stage-debootstrap"
  fi
  if [ ! -f "$tmp/.stage-apt" ]; then
    cp /etc/resolv.conf "$tmp/etc/resolv.conf"
    in_chroot "$tmp" apt-get update -q >/dev/null
    # shellcheck disable=SC2086
    in_chroot "$tmp" apt-get install -y -q --no-install-recommends $packages </dev/null >/dev/null
    in_chroot "$tmp" apt-get clean
    touch "$tmp/.stage-apt"
  fi
  trust_host_cas "$tmp"
  rm -rf "$tmp/opt/posecore-venv"
  in_chroot "$tmp" python3 -m venv /opt/posecore-venv
  in_chroot "$tmp" /opt/posecore-venv/bin/pip install -q --upgrade pip setuptools wheel </dev/null
  echo "$layout" > "$tmp/.posecore-layout"
  rm -rf "$root"
  mv "$tmp" "$root"
  log "chroot ready: $root"
}

sync_posecore() {
  trust_host_cas "$root"
  # copy the engine source (not the venv, not .git) and install it editable in the chroot venv
  local src="$root/opt/posecore-src"
  mkdir -p "$src"
  rm -rf "$src/posecore" "$src/plugins"
  (cd "$here" && tar -cf - --exclude=__pycache__ --exclude='*.egg-info' --exclude=build \
      posecore plugins pyproject.toml $( [ -f README.md ] && echo README.md )) | tar -C "$src" -xf -
  [ -f "$src/README.md" ] || echo "posecore" > "$src/README.md"
  local want have=""
  want="$( (cat "$here/pyproject.toml" "$here"/plugins/*/pyproject.toml 2>/dev/null; echo "with plugins") \
      | sha1sum | cut -c1-16)"
  [ -f "$root/.posecore-installed" ] && have="$(cat "$root/.posecore-installed")"
  if [ "$want" != "$have" ]; then
    log "installing posecore + dependencies into the chroot venv (Python $(in_chroot "$root" python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])'))"
    # posecore and every plugins/*/pyproject.toml, as ./dev installs them on the host (so the
    # dialog offers the same strategies as the host's registry)
    local args=(-e /opt/posecore-src) p
    for p in "$src"/plugins/*/pyproject.toml; do
      [ -f "$p" ] && args+=(-e "/opt/posecore-src/plugins/$(basename "$(dirname "$p")")")
    done
    in_chroot "$root" /opt/posecore-venv/bin/pip install -q --no-build-isolation "${args[@]}" \
      </dev/null >"$root/.posecore-pip.log" 2>&1 \
      || { tail -20 "$root/.posecore-pip.log" >&2; log "pip install of posecore in the chroot failed"; exit 1; }
    echo "$want" > "$root/.posecore-installed"
  fi
}

if [ "${1:-}" != "--sync" ]; then
  if [ ! -x "$root/usr/bin/gimp-console-3.0" ] || [ "$(cat "$root/.posecore-layout" 2>/dev/null)" != "$layout" ]; then
    build_chroot
  fi
fi
[ -x "$root/usr/bin/gimp-console-3.0" ] || { log "no chroot at $root (run .ci/setup-gimp.sh)"; exit 1; }
sync_posecore
