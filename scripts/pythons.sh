#!/usr/bin/env bash
# The Python versions the suite supports, one line each: "<version> <interpreter>", or
# "<version> -" when this machine has none. Looks for pythonX.Y on PATH, then under pyenv.
set -uo pipefail
SUPPORTED=(3.11 3.12)
for version in "${SUPPORTED[@]}"; do
  found=-
  for candidate in "python$version" \
      $(command -v pyenv >/dev/null 2>&1 && ls -d "$(pyenv root)"/versions/"$version"*/bin/"python$version" 2>/dev/null | sort -V | tail -1); do
    if path=$(command -v "$candidate" 2>/dev/null) && \
       [ "$("$path" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)" = "$version" ]; then
      found=$path
      break
    fi
  done
  echo "$version $found"
done
