#!/usr/bin/env bash
# Commit what a running study has exported, with the claims page rebuilt from exactly those files:
#   studies/commit_exports.sh WORK [MESSAGE]
# WORK is the study runner's --work folder. The runner and its jobs (the processes whose command
# line names WORK) are paused with SIGSTOP while the page is rebuilt, checked against the exports on
# disk and committed with them, so that no export lands between the page and the commit; they are
# resumed (SIGCONT) whatever happens.
set -uo pipefail
work="${1:?usage: studies/commit_exports.sh WORK [MESSAGE]}"
message="${2:-claims: exports landed; the page rebuilt}"
cd "$(dirname "$0")/.."
pids=$(pgrep -f -- "$work" | grep -v "^$$\$" || true)
[ -n "$pids" ] && kill -STOP $pids 2> /dev/null
trap '[ -n "$pids" ] && kill -CONT $pids 2> /dev/null' EXIT
.venv/bin/hx-report claims --page docs/claims.md > /dev/null
if .venv/bin/python -m pytest -q -n 0 -p no:cacheprovider tests/test_claims.py -k committed_claims_page > /dev/null; then
  git add results docs/claims.md docs/claims && git commit -q -m "$message" && echo "committed: $message"
else
  echo "the page does not match the exports on disk: nothing committed" >&2
  exit 1
fi
