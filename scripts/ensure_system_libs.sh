#!/usr/bin/env bash
# System packages the project needs: libusb-1.0 (open3d needs it at import time) and chromium
# (the viewer's browser test renders the page headless). Quiet and fast when both are there.
set -euo pipefail
missing=()
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || missing+=(libusb-1.0-0)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing ${missing[*]} with apt-get (open3d needs libusb-1.0-0, the viewer test chromium)"
  # Wait for the dpkg lock rather than fail when another setup (a second clone) is installing.
  apt_wait=(-o DPkg::Lock::Timeout=600)
  apt-get "${apt_wait[@]}" update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get "${apt_wait[@]}" install -y -qq "${missing[@]}" >/dev/null
else
  echo "error: the system packages ${missing[*]} are missing (open3d needs libusb-1.0-0 at import;" >&2
  echo "       the viewer's browser test needs chromium). Install them as root, e.g.:" >&2
  echo "       sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
