#!/usr/bin/env bash
# Installs what microinject needs on a Debian machine, when missing. Sourced by run.sh and test.sh.
set -euo pipefail

# libaravis-dev's aravis-0.8.pc names libusb-1.0 (Requires.private), which pkg-config reads for
# --cflags, but the package does not depend on libusb-1.0-0-dev: both are listed. aravis-tools
# has arv-fake-gv-camera-0.8 for tests/aravis_camera.rs.
MICROINJECT_DEBS=(
  libopencv-dev clang libclang-dev pkg-config libudev-dev libgtk-3-dev libxkbcommon-dev
  mesa-vulkan-drivers xvfb libaravis-dev libusb-1.0-0-dev aravis-tools
)

microinject_missing_debs() {
  local missing=()
  for p in "${MICROINJECT_DEBS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  echo "${missing[@]}"
}

microinject_setup() {
  local missing
  missing=$(microinject_missing_debs)
  if [ -n "$missing" ]; then
    echo "microinject: installing Debian packages: $missing" >&2
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >&2
  fi
  if ! command -v cargo >/dev/null 2>&1; then
    echo "microinject: cargo (Rust 1.95 or newer) is required: install it with rustup" >&2
    exit 1
  fi
  # One target directory outside the clone, so a later clone reuses the (long) OpenCV build.
  export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/microinject/target}"
  mkdir -p "$CARGO_TARGET_DIR"
}
