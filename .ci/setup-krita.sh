#!/usr/bin/env bash
# System part of the Krita adapter's tests: Debian's Krita 5 with its Python plugin support
# (kritarunner + PyQt5), and for the GUI test an X server (Xvfb), synthetic input (xdotool) and
# screenshots (ImageMagick's import). Idempotent; a fast no-op when already installed. Runs as root.
set -euo pipefail
pkgs=(krita python3-pyqt5 python3-sip xvfb xdotool imagemagick x11-utils)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ] && command -v kritarunner >/dev/null && command -v Xvfb >/dev/null; then
  exit 0
fi
if [ "$(id -u)" != 0 ]; then
  echo "setup-krita: need root to install ${missing[*]} (the Krita tests will be skipped)" >&2
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y --no-install-recommends "${missing[@]}" >/tmp/setup-krita.log 2>&1; then
  apt-get update >>/tmp/setup-krita.log 2>&1
  apt-get install -y --no-install-recommends "${missing[@]}" >>/tmp/setup-krita.log 2>&1 \
    || { echo "setup-krita: apt-get install failed, see /tmp/setup-krita.log" >&2; tail -20 /tmp/setup-krita.log >&2; exit 1; }
fi
command -v kritarunner >/dev/null || { echo "setup-krita: kritarunner missing after install" >&2; exit 1; }
for tool in krita Xvfb xdotool import; do
  command -v "$tool" >/dev/null || { echo "setup-krita: $tool missing after install" >&2; exit 1; }
done
