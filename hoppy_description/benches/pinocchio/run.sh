#!/usr/bin/env bash
# Times what one simulator step needs (M, C dq + G, contact Jacobian, dJ dq) for HOPPY with our
# Rust model and with Pinocchio's C++ core (from the PyPI `pin` wheel, header-only), on the
# same state, in the same run, and prints ns/call for both and the ratio.
#
#   hoppy_description/benches/pinocchio/run.sh [ROUNDS]      (default 3 interleaved rounds)
#
# Needs: scripts/setup (the .venv with pin), g++, Debian libeigen3-dev (the wheel ships no
# Eigen headers). Pinocchio is compiled with -O3 -march=native (its best case) and the model is
# built in the benchmark from export_model.py's dump of OUR URDF, so the wheel's prebuilt parser
# library is not linked (with -march=native it crashes on model destruction, see ANCHORS.md).
# The first build of bench.cpp takes minutes; it is cached by source hash.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
ROUNDS="${1:-3}"
PY="$ROOT/.venv/bin/python"
[ -x "$PY" ] || { echo "run.sh: $PY missing: run scripts/setup first" >&2; exit 2; }
PREFIX="$("$PY" -c 'import cmeel, sys; print(cmeel.__path__[0] + ".prefix")' 2>/dev/null || true)"
if [ ! -d "$PREFIX/include/pinocchio" ]; then
    PREFIX="$(echo "$ROOT"/.venv/lib/python3*/site-packages/cmeel.prefix)"
fi
[ -d "$PREFIX/include/pinocchio" ] || { echo "run.sh: Pinocchio headers not found in the venv" >&2; exit 2; }
[ -f /usr/include/eigen3/Eigen/Core ] || { echo "run.sh: install Debian libeigen3-dev" >&2; exit 2; }

OUT="${CARGO_TARGET_DIR:-$ROOT/target}/pinocchio_bench"
mkdir -p "$OUT"
FLAGS=(-std=c++17 -O3 -march=native -DNDEBUG
       -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
       -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
       -I"$PREFIX/include" -I"$PREFIX/include/pinocchio/deprecated" -I/usr/include/eigen3)
KEY="$( (cat "$HERE/bench.cpp"; echo "${FLAGS[*]}"; g++ --version | head -1) | sha256sum | cut -c1-16)"
BIN="$OUT/bench-$KEY"
if [ ! -x "$BIN" ]; then
    echo "building Pinocchio bench (g++ ${FLAGS[*]:0:3} ...), takes a few minutes" >&2
    g++ "${FLAGS[@]}" "$HERE/bench.cpp" -o "$BIN.tmp"
    mv "$BIN.tmp" "$BIN"
fi
"$PY" "$HERE/export_model.py" "$ROOT/hoppy_description/urdf/hoppy.urdf" "$OUT/model.txt"

echo "building Rust bench (cargo --release)" >&2
(cd "$ROOT" && cargo build -q --release -p hoppy_description --example bench_step_terms)
RUST_BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/examples/bench_step_terms"

# The first reference state (q, dq, pf).
STATE=(0.6775473400341059 0.1625452250432301 0.6106187833140417 -1.9902236974849152
       1.309460196965679 2.190022693670043 -0.9920601539101996 -1.6103900804665918
       0.4427015199938702 0.288621572926457 0)

field() { awk -v k="$1" -v f="$2" '$1 " " $2 == k {for (i = 3; i < NF; i++) if ($i == f) print $(i + 1)}' <<<"$3"; }
rust_cpu=(); pin_cpu=(); rust_wall=(); pin_wall=()
for r in $(seq "$ROUNDS"); do
    rust_out="$("$RUST_BIN" "${STATE[@]}")"
    pin_out="$("$BIN" "$OUT/model.txt" "${STATE[@]}")"
    rust_cpu+=("$(field "rust step_terms" cpu_ns "$rust_out")")
    pin_cpu+=("$(field "pinocchio step_terms" cpu_ns "$pin_out")")
    rust_wall+=("$(field "rust step_terms" wall_ns "$rust_out")")
    pin_wall+=("$(field "pinocchio step_terms" wall_ns "$pin_out")")
    echo "round $r (ns/call, median; thread CPU / wall):"
    sed 's/^/    /' <<<"$(grep -v '^values' <<<"$rust_out"; grep -v '^values' <<<"$pin_out")"
done
# Both computed the same numbers?
"$PY" - "$rust_out" "$pin_out" <<'PYEOF'
import sys
vals = [list(map(float, next(l for l in s.splitlines() if l.startswith("values")).split()[1:])) for s in sys.argv[1:3]]
assert len(vals[0]) == len(vals[1]) == 30, "value count"
err = max(abs(a - b) for a, b in zip(*vals))
print(f"same results: max |rust - pinocchio| = {err:.2e} over M, bias, Jhc, dJhc dq")
sys.exit(0 if err < 1e-12 else 1)
PYEOF
med() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
for kind in cpu wall; do
    declare -n rs="rust_$kind" ps="pin_$kind"
    R="$(med "${rs[@]}")"; P="$(med "${ps[@]}")"
    awk -v k="$kind" -v r="$R" -v p="$P" 'BEGIN {printf "step terms (%s time, median of rounds): rust %.1f ns/call, pinocchio %.1f ns/call, rust/pinocchio = %.3f\n", k, r, p, r/p}'
done
