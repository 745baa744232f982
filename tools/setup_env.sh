#!/usr/bin/env bash
# Set up (or refresh) the project's virtual environment from environment.lock.
# Safe to run again: it does nothing when the lock and pyproject.toml are unchanged.
#   TRAVLIB_VENV  where the venv lives (default: .venv in the repo)
#   PYTHON        the interpreter that creates it (default: python3.11, else python3)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${TRAVLIB_VENV:-.venv}
PY=${PYTHON:-$(command -v python3.11 || command -v python3)}
if ! "$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "setup: $PY is not Python 3.11 (environment.lock is resolved for 3.11)" >&2; exit 1
fi
stamp="$VENV/.travlib-env"
want=$(cat environment.lock pyproject.toml | sha256sum | cut -c1-64)
if [ -x "$VENV/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ]; then
  exit 0
fi
echo "setup: installing environment.lock into $VENV" >&2
mkdir -p "$VENV"
# The environment takes about 3 GB; pip also unpacks wheels under TMPDIR. Say so before pip
# fails half-way with "No space left on device".
need_mb=3500
tmpdir=${TMPDIR:-/tmp}
free_mb() { df -Pm "$1" 2>/dev/null | awk 'NR==2 {print $4}'; }
for where in "$VENV" "$tmpdir"; do
  have=$(free_mb "$where")
  if [ -n "$have" ] && [ "$have" -lt "$need_mb" ]; then
    echo "setup: warning: only $have MB free under $where; the environment needs about $need_mb MB" >&2
  fi
done
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# --no-cache-dir: the wheels come from local folders or PyPI once; a second copy in pip's
# cache only costs disk.
pip=("$VENV/bin/python" -m pip --disable-pip-version-check --no-cache-dir)
# --no-compile: pip would byte-compile every module of every package (half of the install's
# 2 minutes on 2 cores); Python compiles the ones that are imported, on first import (about
# 4 s for the book's), and keeps them.
install=("${pip[@]}" install -q --no-compile)
# pip's configuration here names local indexes that hold only some packages; hide its notes on the others
# (pip's output is kept in memory, in $out: a full disk could not hold a log file)
out=
quiet() { printf '%s\n' "$out" | grep -v "is ignored: it is neither a file nor a directory" >&2 || true; }
# After a failed pip call: say why in one line and stop.
die() {
  quiet
  if [[ $out == *"No space left on device"* ]]; then
    echo "setup: out of disk space while installing into $VENV ($(free_mb "$VENV") MB free there," \
      "$(free_mb "$tmpdir") MB under $tmpdir); free about $need_mb MB and run again" >&2
  else
    echo "setup: pip failed (its errors are above)" >&2
  fi
  exit 1
}
if ! out=$("${install[@]}" --require-hashes --no-deps -r environment.lock 2>&1); then
  # Only a missing torch CPU wheel (+cpu) has a fallback: a machine that reaches only PyPI.
  # Install everything else with its hashes, then PyPI's torch release of the same version
  # with its own (CUDA) dependencies; see DEVELOPERS.md.
  printf '%s\n' "$out" | grep -Eq "(No matching distribution found for|Cannot install) torch==[^ ]*\+cpu" || die
  quiet
  echo "setup: the locked torch wheel (+cpu) is not available here; falling back to PyPI's torch" >&2
  tmp=$(mktemp)
  awk '/^torch==/{skip=1} skip&&!/\\$/{skip=0; next} !skip' environment.lock > "$tmp"
  out=$("${install[@]}" --require-hashes --no-deps -r "$tmp" 2>&1) || { rm -f "$tmp"; die; }
  rm -f "$tmp"
  torch_pin=$(sed -n 's/^# pypi-fallback: \(torch==[^ ]*\).*/\1/p' environment.lock)
  out=$("${install[@]}" "$torch_pin" 2>&1) || die
fi
quiet
exec 2> >(grep -v --line-buffered "is ignored: it is neither a file nor a directory" >&2)
"${install[@]}" --no-deps --no-build-isolation -e .
"${pip[@]}" check
echo "$want" > "$stamp"
