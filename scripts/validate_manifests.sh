#!/usr/bin/env bash
# Validates deploy/kubernetes/*.yaml offline against the Kubernetes API
# schemas bundled in kubernetes-validate (PyPI), strictly (no unknown
# fields). No cluster is needed or contacted.
set -euo pipefail
cd "$(dirname "$0")/.."

venv="${MUSCULOPLAN_VENV:-target/venv-manifests}"
if [ ! -x "$venv/bin/kubernetes-validate" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check kubernetes-validate==1.37.0
fi
"$venv/bin/kubernetes-validate" --strict deploy/kubernetes/*.yaml
