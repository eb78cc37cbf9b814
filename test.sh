#!/usr/bin/env bash
# Installs what is missing and runs every test (unit, integration, headless UI) in one profile.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
microinject_setup
# Headless rendering for the UI tests: wgpu on Mesa's CPU Vulkan driver (lavapipe).
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
cargo test --all-targets --no-fail-fast "$@"
