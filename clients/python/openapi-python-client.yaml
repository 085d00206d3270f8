# Configuration of `openapi-python-client generate` (run by clients/generate.sh).
package_name_override: cp_ppo_client
# --isolated and --no-cache: the output must not depend on a ruff configuration found in a
# parent folder (a temp dir in clients/check.sh has none) nor leave a cache in the package.
post_hooks:
  - "ruff check --isolated --no-cache --fix-only --extend-select=I ."
  - "ruff format --isolated --no-cache ."
