#!/usr/bin/env bash
# Installs what is missing, builds, and opens microinject on the built-in simulated rig.
# Extra arguments go to the app (see `./run.sh --help`).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
microinject_setup
# All targets, as ./test.sh builds them: the app and the tests then share one set of
# dependency builds (a binary-only build resolves the dependencies' features differently and
# would compile most of them a second time).
cargo build --all-targets
bin="$CARGO_TARGET_DIR/debug/microinject"
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  echo "microinject: no display; running under Xvfb (xvfb-run)" >&2
  exec xvfb-run -a -s "-screen 0 1920x1080x24" "$bin" "$@"
fi
exec "$bin" "$@"
