#!/usr/bin/env bash
# Fails, printing the diff, when the committed generated clients differ from what
# clients/generate.sh makes from openapi/openapi.json now: after a change to the API, run
# clients/generate.sh and commit its output. The modules of python/cp_ppo_client written by hand
# (python/hand-written-modules.txt) are left out of the comparison.
set -euo pipefail
clients="$(cd "$(dirname "$0")" && pwd)"
fresh="$(mktemp -d)"
trap 'rm -rf "$fresh"' EXIT

if ! "$clients/generate.sh" "$fresh" > "$fresh/generate.log" 2>&1; then
    cat "$fresh/generate.log"
    echo "clients/check.sh: generation failed" >&2
    exit 1
fi
# The committed package without its hand-written modules, against the fresh one without them.
mkdir "$fresh/committed"
cp -R "$clients/python/cp_ppo_client" "$fresh/committed/cp_ppo_client"
while read -r module; do
    case "$module" in '' | '#'*) continue ;; esac
    rm -f "$fresh/committed/cp_ppo_client/$module" "$fresh/python/cp_ppo_client/$module"
done < "$clients/python/hand-written-modules.txt"
status=0
diff -ru --exclude=__pycache__ "$fresh/committed/cp_ppo_client" "$fresh/python/cp_ppo_client" || status=1
diff -u "$clients/typescript/src/schema.ts" "$fresh/typescript/src/schema.ts" || status=1
if [ "$status" -ne 0 ]; then
    echo "clients/check.sh: the generated clients drifted from openapi/openapi.json; run clients/generate.sh" >&2
    exit 1
fi
echo "clients/check.sh: generated clients match openapi/openapi.json"
