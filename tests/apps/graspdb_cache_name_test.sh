#!/usr/bin/env bash
# Test of the grasp database cache names as the script gets them: `deepbin graspdb-path` (the
# C++ launcher, the one definition) gives the default cache for configs that change only what
# the database does not depend on (sim, planner, learner), its own file to a config that changes
# [gripper], [grasps] or [catalog] (the same one for the same tables, different ones for
# different changes; names from the parsed values, so --set gives what the same file gives and an
# unknown --set key is refused), a mesh folder's name to a catalog, an error naming a missing config; and
# the script's graspdb_cache_path (used by bench episodes) prints exactly what the launcher does.
# Usage: graspdb_cache_name_test.sh DEEPBIN_SCRIPT LAUNCHER (build/apps/deepbin)
set -uo pipefail
SCRIPT="${1:?usage: graspdb_cache_name_test.sh DEEPBIN_SCRIPT LAUNCHER}"
LAUNCHER="${2:?usage: graspdb_cache_name_test.sh DEEPBIN_SCRIPT LAUNCHER}"
ROOT="$(cd "$(dirname "$SCRIPT")" && pwd)"
BUILD="$(cd "$(dirname "$LAUNCHER")/.." && pwd)"
APPS="$BUILD/apps"
# The script's function only (running the script would start its main).
eval "$(sed -n '/^graspdb_cache_path() {/,/^}/p' "$SCRIPT")"
declare -F graspdb_cache_path >/dev/null || { echo "FAILED: graspdb_cache_path not found in $SCRIPT"; exit 1; }

WORK="$(mktemp -d /tmp/deepbin_cache_name.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
failures=0
expect() {  # expect WHAT ACTUAL EXPECTED
  if [ "$2" = "$3" ]; then echo "ok: $1"; else echo "FAILED: $1: got '$2', expected '$3'"; failures=$((failures + 1)); fi
}
expect_differ() {  # expect_differ WHAT A B
  if [ "$2" != "$3" ]; then echo "ok: $1"; else echo "FAILED: $1: both '$2'"; failures=$((failures + 1)); fi
}
# The launcher's path for catalog $1 and config $2, checked equal to the script's.
cache() {
  local args=() ours script
  [ -z "$1" ] || args+=(--catalog "$1")
  [ -z "$2" ] || args+=(--config "$2")
  ours="$("$LAUNCHER" graspdb-path "${args[@]}")"
  script="$(graspdb_cache_path "$1" "$2")"
  [ "$ours" = "$script" ] || { echo "FAILED: script '$script' != launcher '$ours' ($1, $2)" >&2; failures=$((failures + 1)); }
  echo "$ours"
}

default_cache="$BUILD/graspdb/builtin.bin"
expect "no config" "$(cache "" "")" "$default_cache"
expect "the shipped default config" "$(cache "" "$ROOT/configs/default.toml")" "$default_cache"
sed 's/^batch_size = 50 /batch_size = 64 /; s/^erp = .*/erp = 0.3/' "$ROOT/configs/default.toml" >"$WORK/learner.toml"
cmp -s "$WORK/learner.toml" "$ROOT/configs/default.toml" && { echo "FAILED: the learner/sim edit changed nothing"; exit 1; }
expect "default copy with another learner and sim" "$(cache "" "$WORK/learner.toml")" "$default_cache"
printf '[learner]\nbatch_size = 3\n[planner.check]\ncheck_crate = false\n' >"$WORK/partial.toml"
expect "partial config without grasp tables" "$(cache "" "$WORK/partial.toml")" "$default_cache"

printf '[gripper]\nmax_opening_m = 0.04  # narrower\n' >"$WORK/g1.toml"
printf '[gripper]\nmax_opening_m = 0.04\n\n[learner]\nbatch_size = 4\n' >"$WORK/g1b.toml"
printf '[gripper]\nmax_opening_m = 0.045\n' >"$WORK/g2.toml"
printf '[grasps.quality]\ncone_facets = 6\n' >"$WORK/q.toml"
g1="$(cache "" "$WORK/g1.toml")"
expect_differ "a gripper change has its own cache" "$g1" "$default_cache"
expect "the same config again" "$(cache "" "$WORK/g1.toml")" "$g1"
expect "the same gripper change, other comments and learner" "$(cache "" "$WORK/g1b.toml")" "$g1"
expect_differ "another gripper change, another cache" "$(cache "" "$WORK/g2.toml")" "$g1"
expect_differ "a grasp quality change has its own cache" "$(cache "" "$WORK/q.toml")" "$default_cache"
expect "--set of the same gripper change" "$("$LAUNCHER" graspdb-path --set gripper.max_opening_m=0.04)" "$g1"
expect "--set outside the grasp tables" "$("$LAUNCHER" graspdb-path --config "$WORK/g1.toml" --set sim.erp=0.3 --set learner.batch_size=8)" "$g1"
if error="$("$LAUNCHER" graspdb-path --set gripper.max_opening=0.04 2>&1)"; then
  echo "FAILED: an unknown --set key gave a path: $error"; failures=$((failures + 1))
else
  case "$error" in *"unknown key (known keys: "*max_opening_m*) echo "ok: an unknown --set key is refused with the known keys" ;;
    *) echo "FAILED: unknown --set key error '$error'"; failures=$((failures + 1)) ;; esac
fi
mkdir -p "$WORK/meshes"
folder="$(cache "$WORK/meshes" "$WORK/learner.toml")"
case "$folder" in
  "$BUILD/graspdb/meshes-"*.bin) echo "ok: a mesh folder is named after the folder" ;;
  *) echo "FAILED: mesh folder cache '$folder'"; failures=$((failures + 1)) ;;
esac
if error="$("$LAUNCHER" graspdb-path --config "$WORK/missing.toml" 2>&1)"; then
  echo "FAILED: a missing config gave a path: $error"; failures=$((failures + 1))
else
  case "$error" in *"missing.toml"*) echo "ok: a missing config is an error naming it" ;;
    *) echo "FAILED: missing config error '$error'"; failures=$((failures + 1)) ;; esac
fi
[ "$failures" -eq 0 ] || exit 1
echo "PASSED"
