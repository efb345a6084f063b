#!/usr/bin/env bash
# Test of the deepbin script's grasp database cache names: a config that changes only what the
# database does not depend on (sim, planner, learner) shares the default cache file, one that
# changes [gripper], [grasps] or [catalog] gets its own, different changes different ones.
# Usage: graspdb_cache_name_test.sh DEEPBIN_SCRIPT
set -uo pipefail
SCRIPT="${1:?usage: graspdb_cache_name_test.sh DEEPBIN_SCRIPT}"
ROOT="$(cd "$(dirname "$SCRIPT")" && pwd)"
BUILD=/build
# The two functions only (running the script would start its main).
eval "$(sed -n '/^grasp_tables() {/,/^}/p;/^graspdb_cache_path() {/,/^}/p' "$SCRIPT")"
declare -F graspdb_cache_path >/dev/null && declare -F grasp_tables >/dev/null ||
  { echo "FAILED: graspdb_cache_path/grasp_tables not found in $SCRIPT"; exit 1; }

WORK="$(mktemp -d /tmp/deepbin_cache_name.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
failures=0
expect() {  # expect WHAT ACTUAL EXPECTED
  if [ "$2" = "$3" ]; then echo "ok: $1"; else echo "FAILED: $1: got '$2', expected '$3'"; failures=$((failures + 1)); fi
}
expect_differ() {  # expect_differ WHAT A B
  if [ "$2" != "$3" ]; then echo "ok: $1"; else echo "FAILED: $1: both '$2'"; failures=$((failures + 1)); fi
}

default_cache="$BUILD/graspdb/builtin.bin"
expect "no config" "$(graspdb_cache_path "" "")" "$default_cache"
expect "the shipped default config" "$(graspdb_cache_path "" "$ROOT/configs/default.toml")" "$default_cache"
sed 's/^batch_size = 50 /batch_size = 64 /; s/^erp = .*/erp = 0.3/' "$ROOT/configs/default.toml" >"$WORK/learner.toml"
cmp -s "$WORK/learner.toml" "$ROOT/configs/default.toml" && { echo "FAILED: the learner/sim edit changed nothing"; exit 1; }
expect "default copy with another learner and sim" "$(graspdb_cache_path "" "$WORK/learner.toml")" "$default_cache"
printf '[learner]\nbatch_size = 3\n[planner.check]\ncheck_crate = false\n' >"$WORK/partial.toml"
expect "partial config without grasp tables" "$(graspdb_cache_path "" "$WORK/partial.toml")" "$default_cache"

printf '[gripper]\nmax_opening_m = 0.04  # narrower\n' >"$WORK/g1.toml"
printf '[gripper]\nmax_opening_m = 0.04\n\n[learner]\nbatch_size = 4\n' >"$WORK/g1b.toml"
printf '[gripper]\nmax_opening_m = 0.045\n' >"$WORK/g2.toml"
printf '[grasps.quality]\ncone_facets = 6\n' >"$WORK/q.toml"
g1="$(graspdb_cache_path "" "$WORK/g1.toml")"
expect_differ "a gripper change has its own cache" "$g1" "$default_cache"
expect "the same gripper change, other comments and learner" "$(graspdb_cache_path "" "$WORK/g1b.toml")" "$g1"
expect_differ "another gripper change, another cache" "$(graspdb_cache_path "" "$WORK/g2.toml")" "$g1"
expect_differ "a grasp quality change has its own cache" "$(graspdb_cache_path "" "$WORK/q.toml")" "$default_cache"
mkdir -p "$WORK/meshes"
folder="$(graspdb_cache_path "$WORK/meshes" "$WORK/learner.toml")"
case "$folder" in
  "$BUILD/graspdb/meshes-"*.bin) echo "ok: a mesh folder is named after the folder" ;;
  *) echo "FAILED: mesh folder cache '$folder'"; failures=$((failures + 1)) ;;
esac
[ "$failures" -eq 0 ] || exit 1
echo "PASSED"
