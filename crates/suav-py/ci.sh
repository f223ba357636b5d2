#!/usr/bin/env bash
# The Python package's checks (called from .ci/run): a virtual environment of its own with
# numpy, pytest and scipy from PyPI; the package installed into it by the README's command,
# `pip install ./crates/suav-py` (pip fetches maturin into an isolated build environment),
# building in the workspace's target folder (CARGO_TARGET_DIR) in the dev profile
# (MATURIN_PEP517_ARGS): of what `cargo test --workspace` compiled there only pyo3, numpy and
# suav-py are compiled again (pyo3's build configuration follows the interpreter); then the
# pytest suite, against the `suav` binary that `cargo test --workspace` built in the same folder.
#
# Environment: CARGO_TARGET_DIR (default: the repository's target/), SUAV_PY_VENV (default:
# $CARGO_TARGET_DIR/suav-py-venv), PYTHON (default: python3).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT="$(pwd)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
VENV="${SUAV_PY_VENV:-$CARGO_TARGET_DIR/suav-py-venv}"
PYTHON="${PYTHON:-python3}"

if ! command -v "$PYTHON" >/dev/null 2>&1; then
  echo "$PYTHON not found: install Python 3.9 or newer to test the Python package" >&2
  exit 1
fi
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check numpy pytest scipy

# The CLI the tests compare against: the binary `cargo test` built, else built now.
if [ ! -x "$CARGO_TARGET_DIR/debug/suav" ]; then
  cargo build -q -p suav-cli
fi
export SUAV_BIN="$CARGO_TARGET_DIR/debug/suav"

# The README's install command; the dev profile here (a user's install builds the release).
MATURIN_PEP517_ARGS="--profile dev" "$VENV/bin/python" -m pip install -q \
  --disable-pip-version-check --force-reinstall --no-deps ./crates/suav-py

set +e
"$VENV/bin/python" -m pytest -q -p no:cacheprovider crates/suav-py/tests
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  # Exit code 5: pytest collected no tests. The suite is in crates/suav-py/tests: finding none
  # means it was not found or not importable, which is a failure here, not a pass.
  echo "crates/suav-py/ci.sh: pytest collected no tests from crates/suav-py/tests" >&2
  exit 1
fi
exit "$rc"
