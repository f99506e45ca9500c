#!/usr/bin/env bash
# Install Debian's Chromium for the browser tests (tests/browser) if /usr/bin/chromium is
# missing. Needs root and apt-get; otherwise it says so and exits 0 (the browser tests
# then skip with a message). Never downloads Playwright's own browsers.
set -u
if [ -x /usr/bin/chromium ]; then exit 0; fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "installing Debian's chromium for the browser tests ..."
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null \
    || echo "could not install chromium; the browser tests will be skipped" >&2
else
  echo "/usr/bin/chromium is missing and cannot be installed here (need root + apt-get);" \
       "the browser tests will be skipped" >&2
fi
exit 0
