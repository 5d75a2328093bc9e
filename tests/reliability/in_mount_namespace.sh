#!/bin/sh
# Runs "$@" in a private mount namespace when it can (root with
# CAP_SYS_ADMIN), so that the tmpfs mounts the store tests make vanish with
# the process, even when ctest kills it on a timeout; otherwise runs "$@" as
# it is (the tests that need a mount then skip, saying why).
if [ "$(id -u)" = 0 ] && command -v unshare >/dev/null 2>&1 &&
   unshare --mount --propagation private true 2>/dev/null; then
  exec unshare --mount --propagation private "$@"
fi
exec "$@"
