#!/usr/bin/env bash
# Mesa's Vulkan driver (lavapipe) lets wgpu/pygfx render on a CPU-only machine; iptables
# makes the network-fault tests' loss and delay (tests/fixtures/netns.py); gcc and the
# Python headers build the exact map's coder (src/revi/codec/_bilevel.c); Chromium and its
# WebDriver run the browser page's test (tests/web/test_page_browser.py).
# Installs them when we are root; otherwise prints the exact command and fails.
set -euo pipefail
# REVI_SYSTEM_PACKAGES overrides the list (the tests use it to check the non-root path).
read -r -a pkgs <<< "${REVI_SYSTEM_PACKAGES:-mesa-vulkan-drivers iptables gcc python3-dev chromium chromium-driver}"
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
  echo "Installing system packages: ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
else
  echo "REVI needs these system packages. Run:" >&2
  echo "  sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
