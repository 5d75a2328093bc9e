#!/usr/bin/env bash
# Names the tests of a ctest run (its LastTest.log) that ran more than once
# under `ctest --repeat until-pass:N`: each failed at least once, and its
# failing output is in the log above. Prints nothing when every test passed
# the first time. Exit status 0 either way (ctest's own says pass or fail).
#
# Usage: scripts/retried-tests.sh BUILD_DIR/Testing/Temporary/LastTest.log
set -euo pipefail
log=${1:?usage: retried-tests.sh LastTest.log}
[ -f "$log" ] || exit 0
retried=$(awk '/^[0-9]+\/[0-9]+ Test: /{sub(/^[0-9]+\/[0-9]+ Test: /, ""); n[$0]++}
               END { for (t in n) if (n[t] > 1) printf "%s (%d runs)\n", t, n[t] }' "$log" | sort)
[ -z "$retried" ] && exit 0
echo
echo "!!! make test: these tests failed first and passed on a retry (see their output above):"
printf "%s\n" "$retried" | sed "s/^/    /"
