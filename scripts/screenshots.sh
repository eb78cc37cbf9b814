#!/usr/bin/env bash
# Refreshes the README's pictures in screenshots/ from the real app, rendered headless: runs the
# tests that take them with MICROINJECT_SCREENSHOT_DIR pointing at screenshots/. A normal test
# run writes them under the target directory instead and leaves the tree unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
microinject_setup
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export MICROINJECT_SCREENSHOT_DIR="$PWD/screenshots"
cargo test --test ui --test ui_imd --test replay -- \
  screenshots_of_the_app refresh_views_shows_every_camera one_click_run_shows_each_phase \
  replay_over_the_shipped_samples
git status --short screenshots/
