#!/usr/bin/env bash
# Regenerates both clients from openapi/openapi.json: the Python package
# python/cp_ppo_client and the TypeScript types typescript/src/schema.ts. With an argument DIR
# it writes DIR/python/cp_ppo_client and DIR/typescript/src/schema.ts instead, which is how
# clients/check.sh compares a fresh generation with the committed one.
#
# The generators are pinned (python/requirements.txt in the venv CP_PPO_PY_VENV, and
# typescript/package-lock.json), so the output is the same on every machine;
# scripts/test_clients.sh installs both.
set -euo pipefail
clients="$(cd "$(dirname "$0")" && pwd)"
spec="$(dirname "$clients")/openapi/openapi.json"
out="${1:-$clients}"
venv="${CP_PPO_PY_VENV:-/var/tmp/cp-ppo-venv}"
mkdir -p "$out/python" "$out/typescript/src"

# The generator warns that it cannot model StreamMessage (a oneOf of allOfs): that is the
# WebSocket's message type, which python/cp_ppo_stream.py parses by hand.
# ruff, which formats the output in the generator's post-hooks, is looked up on PATH.
PATH="$venv/bin:$PATH" openapi-python-client generate --path "$spec" --meta none \
    --config "$clients/python/openapi-python-client.yaml" \
    --output-path "$out/python/cp_ppo_client" --overwrite

"$clients/typescript/node_modules/.bin/openapi-typescript" "$spec" \
    --output "$out/typescript/src/schema.ts"
