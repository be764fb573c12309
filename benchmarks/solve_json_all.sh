#!/bin/bash
# The results a refactor must keep bit for bit: `antlink solve --json` on every shipped scene
# (plus paper with K = 3 corridors, paper's classic colony, warehouse with radius 0.2), each
# written to OUTDIR/NAME.json with the timing field (elapsed_s) dropped. Compare two runs with
#   diff -r BEFORE AFTER --exclude='*.raw.json' --exclude='*.err'
# (the "source" field holds the checkout's path: run both from the same checkout).
# usage: bash benchmarks/solve_json_all.sh OUTDIR   (with antlink on PATH)
set -u
out=${1:?usage: solve_json_all.sh OUTDIR}
mkdir -p "$out"
for s in concave forest maze narrow-gap paper touching u-trap wall-touching warehouse; do
  antlink solve "$s" --json > "$out/$s.raw.json" 2> "$out/$s.err" &
done
antlink solve paper --corridors 3 --json > "$out/paper-k3.raw.json" 2> "$out/paper-k3.err" &
antlink solve paper --variant classic --json > "$out/paper-classic.raw.json" 2> "$out/paper-classic.err" &
antlink solve warehouse --radius 0.2 --json > "$out/warehouse-r.raw.json" 2> "$out/warehouse-r.err" &
wait
python3 - "$out" <<'PY'
import json, pathlib, sys

def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k != "elapsed_s"}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o

bad = 0
for p in sorted(pathlib.Path(sys.argv[1]).glob("*.raw.json")):
    try:
        data = json.loads(p.read_text())
    except ValueError as exc:
        print(f"solve_json_all: {p.name}: not JSON ({exc}); see {p.with_suffix('').with_suffix('.err')}")
        bad += 1
        continue
    p.with_name(p.name.replace(".raw", "")).write_text(json.dumps(strip(data), indent=1, sort_keys=True))
sys.exit(1 if bad else 0)
PY
