#!/usr/bin/env bash
# Regenerates both clients from openapi/openapi.json: the Python package
# python/cp_ppo_client and the TypeScript types typescript/src/schema.ts. With an argument DIR
# it writes DIR/python/cp_ppo_client and DIR/typescript/src/schema.ts instead, which is how
# clients/check.sh compares a fresh generation with the committed one.
#
# The package also holds modules written by hand (the env server and its protocol), listed in
# python/hand-written-modules.txt: the generator, which wipes its output folder, writes into a
# temporary folder, the hand-written modules are copied into it from python/cp_ppo_client, and
# only then does it replace the package.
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
generated="$(mktemp -d)"
trap 'rm -rf "$generated"' EXIT

# The generator warns that it cannot model StreamMessage (a oneOf of allOfs): that is the
# WebSocket's message type, which python/cp_ppo_stream.py parses by hand.
# ruff, which formats the output in the generator's post-hooks, is looked up on PATH.
PATH="$venv/bin:$PATH" openapi-python-client generate --path "$spec" --meta none \
    --config "$clients/python/openapi-python-client.yaml" \
    --output-path "$generated/cp_ppo_client" --overwrite

while read -r module; do
    case "$module" in '' | '#'*) continue ;; esac
    if [ -e "$generated/cp_ppo_client/$module" ]; then
        echo "generate.sh: the generator made $module, which python/hand-written-modules.txt lists as written by hand" >&2
        exit 1
    fi
    if [ ! -f "$clients/python/cp_ppo_client/$module" ]; then
        echo "generate.sh: python/cp_ppo_client/$module, listed in python/hand-written-modules.txt, is missing" >&2
        exit 1
    fi
    cp "$clients/python/cp_ppo_client/$module" "$generated/cp_ppo_client/$module"
done < "$clients/python/hand-written-modules.txt"
rm -rf "$out/python/cp_ppo_client"
cp -R "$generated/cp_ppo_client" "$out/python/cp_ppo_client"

"$clients/typescript/node_modules/.bin/openapi-typescript" "$spec" \
    --output "$out/typescript/src/schema.ts"
