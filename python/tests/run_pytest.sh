#!/usr/bin/env bash
# Runs one Python test file with the test virtual environment's pytest (ctest's python.* tests).
# Exit code 77 (ctest: skipped) when the virtual environment is missing: ./deepbin test makes it.
# Usage: run_pytest.sh VENV_PYTHON TEST_FILE [pytest options]
set -uo pipefail
venv_python="${1:?usage: run_pytest.sh VENV_PYTHON TEST_FILE}"
test_file="${2:?usage: run_pytest.sh VENV_PYTHON TEST_FILE}"
shift 2
if [ ! -x "$venv_python" ]; then
  echo "SKIPPED: no test virtual environment at $venv_python (./deepbin test sets it up)"
  exit 77
fi
cd "$(dirname "$test_file")" || exit 1
exec "$venv_python" -m pytest -q -p no:cacheprovider "$(basename "$test_file")" "$@"
