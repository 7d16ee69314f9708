#!/usr/bin/env bash
# Release wheels of glassrs: one abi3 wheel (CPython >= 3.10) per platform, manylinux2014
# (glibc >= 2.17), for x86_64 and aarch64, built by maturin with zig as the linker.
#
# The wheels are built from a clean export of a commit (default HEAD), so nothing uncommitted in
# the work tree goes in. They land in dist/ (ignored by git).
#
#   scripts/build_wheels.sh [REF]
#
# Needs maturin and ziglang in the Python environment (pip install 'maturin>=1.7,<2' ziglang) and
# the rustup targets (rustup target add x86_64-unknown-linux-gnu aarch64-unknown-linux-gnu).
# Environment: PYTHON (default: .venv/bin/python when there is one, else python3); TARGETS (default:
# both); CARGO_TARGET_DIR (default: target/wheels, apart from the development builds).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
REF=${1:-HEAD}
TARGETS=${TARGETS:-"x86_64-unknown-linux-gnu aarch64-unknown-linux-gnu"}
if [[ -z "${PYTHON:-}" ]]; then
    if [[ -x "$ROOT/.venv/bin/python" ]]; then PYTHON="$ROOT/.venv/bin/python"; else PYTHON=python3; fi
fi
PY=$("$PYTHON" -c 'import sys; print(sys.executable)')
"$PY" -m maturin --version >/dev/null 2>&1 || { echo "maturin missing: $PY -m pip install 'maturin>=1.7,<2'" >&2; exit 1; }
"$PY" -c 'import ziglang' 2>/dev/null || { echo "zig missing: $PY -m pip install ziglang" >&2; exit 1; }
for t in $TARGETS; do
    rustup target list --installed | grep -qx "$t" || { echo "rust target missing: rustup target add $t" >&2; exit 1; }
done

COMMIT=$(git -C "$ROOT" rev-parse --verify "$REF^{commit}")
SRC=$(mktemp -d)
trap 'rm -rf "$SRC"' EXIT
git -C "$ROOT" archive --format=tar "$COMMIT" | tar -x -C "$SRC"
VERSION=$(sed -n 's/^version = "\(.*\)"$/\1/p' "$SRC/pyproject.toml" | head -1)
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target/wheels}
mkdir -p "$ROOT/dist"

# maturin runs `python3 -m ziglang`: the environment's interpreter comes first on PATH
export PATH="$(dirname "$PY"):$PATH"
for t in $TARGETS; do
    echo "== $t (from ${COMMIT:0:12})"
    (cd "$SRC" && "$PY" -m maturin build --release --locked --zig --compatibility manylinux2014 \
        --target "$t" --out "$ROOT/dist")
done

echo "== wheels"
status=0
for t in $TARGETS; do
    arch=${t%%-*}
    w=$(ls "$ROOT"/dist/glassrs-"$VERSION"-cp310-abi3-*manylinux*"$arch"*.whl 2>/dev/null | head -1 || true)
    if [[ -z "$w" ]]; then
        echo "no abi3 manylinux wheel for $arch in dist/" >&2
        status=1
        continue
    fi
    tags=$(unzip -p "$w" "glassrs-$VERSION.dist-info/WHEEL" | sed -n 's/^Tag: //p' | tr '\n' ' ')
    so=$(unzip -l "$w" | awk '/glassrs\/_core\.abi3\.so$/ {print $1}')
    printf '%s  %s bytes  tags: %s _core.abi3.so: %s bytes\n' "$(basename "$w")" "$(stat -c %s "$w")" "$tags" "$so"
    [[ -n "$so" ]] || { echo "$w: no glassrs/_core.abi3.so inside" >&2; status=1; }
done
exit $status
