#!/usr/bin/env bash
# Install antlink as a user would, outside the checkout, and use it (docs/install.md).
#
#   bash .ci/outside.sh        (from .ci/run after the test suite; CI=true, no stdin)
#
# 1. builds the sdist (python -m build) and, from it, one wheel per Python found (3.10 to
#    3.13), each repaired to a manylinux tag with auditwheel;
# 2. for every such Python: a fresh venv in a temporary directory, `pip install` of the
#    repaired wheel alone, then from an EMPTY directory the user checks (check_* below);
# 3. again on the lowest dependency versions the wheel declares (uv, lowest-direct), on the
#    oldest and the newest Python found;
# 4. the sdist: unpacked, installed in a fresh venv with its test extra; its test suite
#    collects with no error and passes against the installed package.
#
# Each check is one function taking the venv; add one and name it in USER_CHECKS.
# Environment: KEEP=1 keeps the temporary directory; SERVE_TIMEOUT (s, default 120).
set -euo pipefail

REPO=$(cd "$(dirname "$0")/.." && pwd)
WORK=$(mktemp -d "${TMPDIR:-/tmp}/antlink-outside.XXXXXX")
SERVER_PID=""
T0=$SECONDS

cleanup() {
  if [ -n "$SERVER_PID" ]; then kill "$SERVER_PID" 2>/dev/null && wait "$SERVER_PID" 2>/dev/null || true; fi
  if [ "${KEEP:-0}" = 1 ]; then echo "outside: kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT

# Nothing of the checkout may leak into the installs: no venv, no path, no prompts (and
# python -I where the current folder, the checkout, would be on sys.path); the
# viewer's user scenes go to the temporary directory.
unset VIRTUAL_ENV PYTHONPATH PYTHONHOME
export PIP_NO_INPUT=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_PROGRESS_BAR=off
export UV_PYTHON_DOWNLOADS=never UV_NO_PROGRESS=1
export XDG_DATA_HOME="$WORK/xdg"

# the paper's numbers (README, docs/algorithm.md)
PAPER_DIJKSTRA=229.0611
PAPER_OPTIMUM=168.3719
USER_CHECKS="check_version check_scenes check_solve_paper check_solve_warehouse \
check_example check_serve check_own_map"

log() { printf 'outside: %s\n' "$*"; }
step() { printf '\noutside: == %s  (%ds so far)\n' "$*" "$((SECONDS - T0))"; }
die() { printf 'outside: FAILED: %s\n' "$*" >&2; exit 1; }

# --- the machine's Pythons -------------------------------------------------------------

# The interpreter of Python 3.X that can make a venv with pip, or nothing. A pyenv shim of a
# version that is not selected fails to run, so every candidate is run once.
find_python() {
  local minor=$1 c
  for c in "python3.$minor" "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3."$minor".*/bin/python3."$minor" \
           "/usr/local/bin/python3.$minor" "/usr/bin/python3.$minor"; do
    if "$c" -c "import sys, venv, ensurepip; sys.exit(sys.version_info[:2] != (3, $minor))" \
        >/dev/null 2>&1; then
      "$c" -c 'import sys; print(sys.executable)'
      return 0
    fi
  done
  return 0
}

# --- tools and builds ------------------------------------------------------------------

setup_tools() {
  step "tools: build, auditwheel, patchelf, uv (in $WORK/tools)"
  python3 -m venv "$WORK/tools"
  "$WORK/tools/bin/pip" install -q "build>=1.2" "auditwheel>=6.1" "patchelf>=0.17" "uv>=0.5" \
    >"$WORK/tools.log" 2>&1 || { cat "$WORK/tools.log"; die "installing the tools"; }
  TOOLS="$WORK/tools/bin"
  VERSION=$("$TOOLS/python" -c "import re, sys; print(re.search(r'__version__ = \"(.+)\"', \
open(sys.argv[1]).read()).group(1))" "$REPO/planner/_version.py")
  log "antlink version in planner/_version.py: $VERSION"
}

build_sdist() {
  step "sdist: python -m build --sdist"
  "$TOOLS/python" -m build --sdist --outdir "$WORK/dist" "$REPO" >"$WORK/sdist.log" 2>&1 \
    || { tail -20 "$WORK/sdist.log"; die "python -m build --sdist"; }
  SDIST=$(ls "$WORK"/dist/antlink-*.tar.gz)
  log "built $(basename "$SDIST")"
}

# The sdist holds every tracked file of the code, tests, docs, scenes, benchmarks and
# examples (a missing test helper broke collection before), the license, and nothing built.
check_sdist_contents() {
  step "sdist contents"
  local tracked="$WORK/tracked.txt"
  if git -C "$REPO" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$REPO" ls-files -- planner viewer tests scenes docs benchmarks examples \
      LICENSE README.md pyproject.toml setup.py MANIFEST.in >"$tracked"
  else
    : >"$tracked"  # not a git checkout: only the fixed list below
  fi
  "$TOOLS/python" - "$SDIST" "$tracked" <<'EOF'
import sys, tarfile
sdist, tracked = sys.argv[1:]
with tarfile.open(sdist) as tar:
    names = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name and m.isfile()}
need = {"LICENSE", "README.md", "pyproject.toml", "planner/__init__.py", "planner/colony/_kernel.c",
        "planner/py.typed", "planner/formats/__init__.py", "viewer/app.py", "scenes/paper.json",
        "scenes/warehouse.yaml", "scenes/warehouse.pgm", "tests/conftest.py", "tests/support/helpers.py",
        "docs/install.md"}
need |= {line.strip() for line in open(tracked) if line.strip()}
missing = sorted(need - names)
built = sorted(n for n in names if n.endswith((".so", ".pyc")) or "__pycache__" in n)
top = sorted({n.split("/")[0] for n in names if "/" in n})
print(f"outside: sdist: {len(names)} entries; folders {', '.join(top)}")
if missing:
    sys.exit(f"outside: FAILED: the sdist lacks {len(missing)} file(s): {missing[:10]}")
if built:
    sys.exit(f"outside: FAILED: the sdist holds built files: {built[:10]}")
EOF
}

# A wheel for one Python, built from the sdist (as pip would), repaired to a manylinux tag.
build_wheel() {
  local py=$1 tag=$2 raw="$WORK/raw/$2"
  step "wheel for $tag: built from the sdist, auditwheel repair"
  "$TOOLS/uv" build -q --wheel --python "$py" --out-dir "$raw" "$SDIST" >"$WORK/wheel-$tag.log" 2>&1 \
    || { tail -20 "$WORK/wheel-$tag.log"; die "building the wheel for $tag"; }
  "$TOOLS/auditwheel" show "$raw"/*.whl 2>&1 | grep -v '^INFO' | tr '\n' ' ' | sed 's/  */ /g'; echo
  PATH="$TOOLS:$PATH" "$TOOLS/auditwheel" repair --wheel-dir "$WORK/wheels/$tag" "$raw"/*.whl \
    >"$WORK/repair-$tag.log" 2>&1 || { tail -20 "$WORK/repair-$tag.log"; die "auditwheel repair"; }
  WHEEL=$(ls "$WORK/wheels/$tag"/*.whl)
  case "$(basename "$WHEEL")" in
    *manylinux*) log "repaired: $(basename "$WHEEL")" ;;
    *) die "the repaired wheel has no manylinux tag: $(basename "$WHEEL")" ;;
  esac
  check_wheel_contents "$WHEEL"
}

check_wheel_contents() {
  "$TOOLS/python" - "$1" <<'EOF'
import sys, zipfile
names = {n for n in zipfile.ZipFile(sys.argv[1]).namelist() if not n.endswith("/")}
need = ["planner/__init__.py", "planner/_version.py", "planner/py.typed",
        "planner/formats/__init__.py", "planner/formats/rosmap.py", "viewer/app.py",
        "antlink_scenes/paper.json", "antlink_scenes/warehouse.pgm"]
missing = [n for n in need if n not in names]
if not any(n.startswith("planner/colony/_kernel.") and n.endswith(".so") for n in names):
    missing.append("planner/colony/_kernel.*.so (the compiled loop)")
if not any(n.endswith(".dist-info/licenses/LICENSE") for n in names):
    missing.append("*.dist-info/licenses/LICENSE")
top = sorted({n.split("/")[0] for n in names})
print(f"outside: wheel: {len(names)} files; top level {', '.join(top)}")
if missing:
    sys.exit(f"outside: FAILED: the wheel lacks {missing}")
stray = sorted(t for t in top if t not in {"planner", "viewer", "antlink_scenes"}
               and not t.endswith(".dist-info"))
if stray:
    sys.exit(f"outside: FAILED: unexpected top-level names in the wheel: {stray}")
EOF
}

# --- what a user does, from an empty directory -----------------------------------------

check_version() {
  local out
  out=$("$1/bin/antlink" --version)
  [ "$out" = "antlink $VERSION" ] || die "antlink --version printed '$out', not 'antlink $VERSION'"
  log "antlink --version: $out"
}

check_scenes() {
  "$1/bin/antlink" scenes >scenes.txt || die "antlink scenes: exit $?"
  grep -q '^paper ' scenes.txt && grep -q '^warehouse ' scenes.txt \
    || { cat scenes.txt; die "antlink scenes does not list paper and warehouse"; }
  log "antlink scenes: $(wc -l <scenes.txt) scenes"
}

check_solve_paper() {
  timeout 300 "$1/bin/antlink" solve paper --json >paper.json || die "antlink solve paper: exit $?"
  "$1/bin/python" - "$PAPER_DIJKSTRA" "$PAPER_OPTIMUM" <<'EOF'
import json, sys
dijkstra, optimum = map(float, sys.argv[1:])
r = json.load(open("paper.json"))
got = (r["dijkstra"]["length"], r["optimum"]["global_length"], r["aco"]["length"])
print(f"outside: antlink solve paper: Dijkstra {got[0]:.4f}, global {got[1]:.4f}, "
      f"colony {got[2]:.4f} (kernel {r['aco'].get('kernel')})")
if round(got[0], 4) != dijkstra or round(got[1], 4) != optimum or abs(got[2] - optimum) > 0.01:
    sys.exit(f"outside: FAILED: solve paper gave {got}, not {dijkstra}, {optimum}, ~{optimum}")
if r["aco"].get("kernel") != "c":  # the wheel holds the compiled loop: it must load
    sys.exit(f"outside: FAILED: solve paper ran the {r['aco'].get('kernel')} kernel, not c")
EOF
}

check_solve_warehouse() {
  timeout 300 "$1/bin/antlink" solve warehouse --json >warehouse.json \
    || die "antlink solve warehouse: exit $?"
  "$1/bin/python" - <<'EOF'
import json, sys
r = json.load(open("warehouse.json"))
if not r["reachable"] or not r["aco"]["length"] >= r["optimum"]["global_length"] > 0:
    sys.exit(f"outside: FAILED: solve warehouse: {str(r)[:300]}")
print(f"outside: antlink solve warehouse: colony {r['aco']['length']:.4f}, "
      f"global {r['optimum']['global_length']:.4f}, radius {r['radius']}")
EOF
}

# The library example, copied alone into the empty directory (it prints the path's length).
check_example() {
  local example="$REPO/examples/plan_path.py"
  [ -f "$example" ] || die "the library example $example is not in the tree"
  cp "$example" .
  timeout 300 "$1/bin/python" plan_path.py >example.txt || { cat example.txt; die "python plan_path.py: exit"; }
  grep -q "168\.37" example.txt || { cat example.txt; die "plan_path.py did not print ~168.37"; }
  log "python plan_path.py: $(tr '\n' ' ' <example.txt | cut -c1-200)"
}

# `antlink serve` on a free port until GET / answers 200, then stopped.
check_serve() {
  local venv=$1 port
  port=$("$venv/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0));
print(s.getsockname()[1])')
  "$venv/bin/antlink" serve --port "$port" </dev/null >serve.log 2>&1 &
  SERVER_PID=$!
  if ! "$venv/bin/python" - "$port" "$SERVER_PID" "${SERVE_TIMEOUT:-120}" <<'EOF'
import os, sys, time, urllib.request
port, pid, limit = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
start = time.monotonic()
while time.monotonic() - start < limit:
    if not os.path.exists(f"/proc/{pid}"):
        sys.exit("outside: FAILED: antlink serve exited before answering")
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as reply:
            if reply.status == 200:
                print(f"outside: antlink serve: GET / -> 200 after "
                      f"{time.monotonic() - start:.1f} s (port {port})")
                sys.exit(0)
    except OSError:
        pass
    time.sleep(0.25)
sys.exit(f"outside: FAILED: antlink serve did not answer GET / with 200 in {limit:.0f} s")
EOF
  then
    cat serve.log
    die "antlink serve"
  fi
  kill "$SERVER_PID"
  wait "$SERVER_PID" 2>/dev/null || true  # a server stopped by SIGTERM
  SERVER_PID=""
}

# A SLAM-like ROS map without start/target in its YAML (own_map_check.py draws it): solve
# --path-out in the three formats for the colony, Dijkstra and global paths, each read back
# (S to T, no zero-length segment, the radius from every occupied/unknown cell centre), and
# serve on it with --start/--target until GET / answers 200.
check_own_map() {
  mkdir -p own-map
  (cd own-map && timeout 600 "$1/bin/python" -I "$REPO/.ci/own_map_check.py" "$1/bin/antlink") \
    || die "own map: solve --path-out / serve with --start/--target"
}

# Every user check, in order, from one new empty directory.
user_checks() {
  local venv=$1 empty
  empty=$(mktemp -d "$WORK/empty.XXXX")
  cd "$empty"  # not in a subshell: the EXIT trap must see a running server's SERVER_PID
  for check in $USER_CHECKS; do "$check" "$venv"; done
  cd "$WORK"
}

# --- the runs --------------------------------------------------------------------------

run_python() {
  local py=$1 tag=$2 venv="$WORK/venv-$2"
  build_wheel "$py" "$tag"
  step "$tag: fresh venv outside the tree, pip install of the repaired wheel"
  "$py" -m venv "$venv"
  "$venv/bin/pip" install -q "$WHEEL" || die "pip install $(basename "$WHEEL")"
  user_checks "$venv"
  TRIED="$TRIED $tag"
}

# The lowest versions the wheel allows: its requirements, resolved lowest-direct by uv.
run_lowest() {
  local py=$1 tag=$2 venv="$WORK/venv-lowest-$2" wheel
  wheel=$(ls "$WORK/wheels/$tag"/*.whl)
  step "$tag: the lowest dependency versions the wheel declares (uv --resolution lowest-direct)"
  "$TOOLS/uv" venv -q --python "$py" "$venv"
  "$TOOLS/uv" pip install -q --python "$venv/bin/python" --no-deps "$wheel"
  "$venv/bin/python" -I -c "import importlib.metadata as m
print('\n'.join(r for r in m.requires('antlink') if 'extra ==' not in r))" >"$WORK/requires.txt"
  "$TOOLS/uv" pip install -q --python "$venv/bin/python" --resolution lowest-direct \
    -r "$WORK/requires.txt" || die "installing the lowest versions"
  log "lowest: $("$venv/bin/python" -I -c "import importlib.metadata as m, re
names = dict.fromkeys(re.split('[ <>=!;\[]', r)[0] for r in open('$WORK/requires.txt') if r.strip())
print(' '.join(f'{n}=={m.version(n)}' for n in names))")"
  user_checks "$venv"
  [ -n "${LOWEST_VENV:-}" ] || LOWEST_VENV=$venv
}

# The sdist as a packager uses it: unpacked, installed with its test extra, tests collected.
# pytest runs with --import-mode=append from the unpacked folder, so `import planner` is the
# installed package (with its compiled loop), not the folder's copy.
run_sdist() {
  local dir="$WORK/sdist" venv="$WORK/venv-sdist" out
  step "sdist: unpacked, pip install '.[test]' in a fresh venv, pytest --collect-only"
  mkdir -p "$dir"
  tar xzf "$SDIST" -C "$dir"
  dir=$(ls -d "$dir"/antlink-*)
  python3 -m venv "$venv"
  (cd "$dir" && "$venv/bin/pip" install -q '.[test]') || die "pip install '.[test]' from the sdist"
  out=$(cd "$dir" && "$venv/bin/pytest" --import-mode=append -q -p no:cacheprovider \
        --collect-only 2>&1) || { echo "$out" | tail -30; die "pytest --collect-only in the sdist"; }
  echo "$out" | tail -1
  echo "$out" | tail -1 | grep -Eq '^[0-9]+ tests? collected' \
    || die "pytest --collect-only in the sdist: $(echo "$out" | tail -1)"
  step "sdist: the whole test suite against the installed package"
  (cd "$dir" && CI=true "$venv/bin/pytest" --import-mode=append -q -p no:cacheprovider) \
    || die "the test suite from the sdist"
  SDIST_DIR=$dir
}

# The lowest versions under a few fast test files (the sdist's tests, the oldest Python's
# lowest venv).
run_lowest_tests() {
  step "lowest versions: tests/test_paper.py test_formats.py test_cli.py test_viewer.py"
  "$TOOLS/uv" pip install -q --python "$LOWEST_VENV/bin/python" pytest hypothesis networkx
  (cd "$SDIST_DIR" && "$LOWEST_VENV/bin/pytest" --import-mode=append -q -p no:cacheprovider \
     tests/test_paper.py tests/test_formats.py tests/test_cli.py tests/test_viewer.py) \
    || die "tests on the lowest versions"
}

main() {
  local minor py found="" lowest="" newest="" tag
  TRIED=""
  cd "$WORK"  # not the checkout: nothing below may find its planner/ or antlink.egg-info/
  step "Pythons on this machine"
  for minor in 10 11 12 13; do
    py=$(find_python "$minor")
    if [ -n "$py" ]; then
      log "python3.$minor: $py"
      found="$found $minor:$py"
    else
      log "python3.$minor: not found"
    fi
  done
  [ -n "$found" ] || die "no Python 3.10 to 3.13 on this machine"
  setup_tools
  build_sdist
  check_sdist_contents
  for item in $found; do
    minor=${item%%:*}; py=${item#*:}; tag="py3$minor"
    run_python "$py" "$tag"
    [ -n "$lowest" ] || lowest="$py $tag"  # the oldest Python found, 3.10 on this image
    newest="$py $tag"
  done
  # the lowest versions on the oldest Python and on the newest (whose floors are the first
  # releases with its wheels: pyproject.toml's environment markers)
  # shellcheck disable=SC2086
  run_lowest $lowest
  # shellcheck disable=SC2086
  [ "$newest" = "$lowest" ] || run_lowest $newest
  run_sdist
  run_lowest_tests
  step "done: the wheel on$TRIED, the lowest versions on ${lowest#* } and ${newest#* }, the sdist; $((SECONDS - T0)) s"
}

main "$@"
