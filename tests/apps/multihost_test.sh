#!/usr/bin/env bash
# Multi-host test of the scale-out (issue 6): three network namespaces ("hosts") joined by veth
# pairs to a bridge in a fourth, LCM udpm with ttl=1 on a group/port of this run only. Hosts 1
# and 2 run deepbin_sim + deepbin_planner (worker 0, worker 1), host 3 the training agent.
# Passes when training steps arrive from both hosts, when killing host 1's simulator leaves
# host 2's worker running (its steps keep arriving; worker 0 is reported unhealthy), and when
# host 1's restarted simulator rejoins (its steps arrive again).
# Usage: multihost_test.sh APPS_DIR GRASPDB_CACHE_FILE. Exit 77 (ctest SKIP) without root or netns.
set -uo pipefail

APPS="${1:?usage: multihost_test.sh APPS_DIR GRASPDB_CACHE_FILE}"
CACHE="${2:?usage: multihost_test.sh APPS_DIR GRASPDB_CACHE_FILE}"

skip() { echo "SKIPPED: $*"; exit 77; }
fail() { echo "FAILED: $*"; dump_logs; exit 1; }

[ "$(id -u)" -eq 0 ] || skip "needs root to create network namespaces"
# Debian's ip by absolute path (as the launcher resolves its tools), never the first one on PATH;
# a variable, not a function: `"$IP" netns exec NS PROGRAM &` must stay one process (see below).
IP=/usr/bin/ip
[ -x "$IP" ] || skip "no $IP (Debian package iproute2)"
for app in deepbin_sim deepbin_planner deepbin_agent; do
  [ -x "$APPS/$app" ] || fail "$APPS/$app is not built"
done

# Names unique to this run (interface names: at most 15 characters).
TAG="$(printf '%04x%04x' $(( $$ & 0xffff )) $(( RANDOM & 0xffff )))"
HUB="dbmh-$TAG-hub"
HOSTS=("dbmh-$TAG-h1" "dbmh-$TAG-h2" "dbmh-$TAG-h3")
BRIDGE="br$TAG"
WORK="$(mktemp -d /tmp/deepbin_multihost.XXXXXX)"
PIDS=()
CREATED_NS=()

cleanup() {
  local pid ns
  for pid in "${PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  sleep 0.3
  for pid in "${PIDS[@]}"; do kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  # Deleting a namespace deletes the veth ends and the bridge inside it.
  for ns in "${CREATED_NS[@]}"; do "$IP" netns del "$ns" 2>/dev/null || true; done
  rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

dump_logs() {
  local f
  for f in "$WORK"/*.log; do
    [ -f "$f" ] || continue
    echo "----- $(basename "$f") (last 15 lines)"
    tail -n 15 "$f"
  done
}

"$IP" netns add "$HUB" 2>/dev/null || skip "cannot create network namespaces ('ip netns add' failed)"
CREATED_NS+=("$HUB")
"$IP" -n "$HUB" link set lo up
"$IP" -n "$HUB" link add "$BRIDGE" type bridge || fail "cannot create a bridge"
"$IP" -n "$HUB" link set "$BRIDGE" up
# Multicast flooded to every port (no IGMP snooping: no querier in this little network).
echo 0 | "$IP" netns exec "$HUB" tee "/sys/class/net/$BRIDGE/bridge/multicast_snooping" >/dev/null 2>&1 || true
OCTET=$(( RANDOM % 200 + 20 ))  # the hosts' subnet 10.213.OCTET.0/24 (only inside these namespaces)
for i in 0 1 2; do
  ns="${HOSTS[$i]}"
  "$IP" netns add "$ns" || fail "cannot create namespace $ns"
  CREATED_NS+=("$ns")
  "$IP" -n "$ns" link set lo up
  # The host end (v<tag><i>h) in the host namespace, the bridge end (v<tag><i>b) in the hub.
  "$IP" -n "$HUB" link add "v$TAG${i}b" type veth peer name "v$TAG${i}h" || fail "cannot create a veth pair"
  "$IP" -n "$HUB" link set "v$TAG${i}h" netns "$ns"
  "$IP" -n "$HUB" link set "v$TAG${i}b" master "$BRIDGE" up
  "$IP" -n "$ns" addr add "10.213.$OCTET.$((i + 1))/24" dev "v$TAG${i}h" || fail "cannot address $ns"
  "$IP" -n "$ns" link set "v$TAG${i}h" up
  # Multicast leaves only through the veth to the bridge; nothing else is routable.
  "$IP" -n "$ns" route add 224.0.0.0/4 dev "v$TAG${i}h" || fail "cannot add the multicast route in $ns"
done

GROUP="239.255.$(( RANDOM % 200 + 20 )).$(( RANDOM % 250 + 1 ))"
PORT=$(( 20000 + RANDOM % 40000 ))
URL="udpm://$GROUP:$PORT?ttl=1"
echo "namespaces ${HOSTS[*]} on bridge $BRIDGE (in $HUB), LCM '$URL'"

# (Processes are started with `ip netns exec NS PROGRAM &` directly: ip execs the program,
# so $! is the program's own pid, which the test kills.)
# Planner of host $1 (index 0/1) for worker $1, waited for until it serves.
start_planner() {
  local i="$1" log="$WORK/planner$1.log"
  mkdir -p "$(dirname "$CACHE")"
  "$IP" netns exec "${HOSTS[$i]}" "$APPS/deepbin_planner" --lcm-url "$URL" --allow-off-host --worker-id "$i" \
    --graspdb-cache "$CACHE" >"$log" 2>&1 &
  local pid=$! t
  PIDS+=("$pid")
  for t in $(seq 1 3000); do
    grep -q 'catalog items (hash' "$log" 2>/dev/null && return 0
    kill -0 "$pid" 2>/dev/null || fail "planner on host $((i + 1)) exited"
    sleep 0.1
  done
  fail "planner on host $((i + 1)) not serving after 300 s"
}
start_planner 0   # builds the grasp database cache when missing
start_planner 1

"$IP" netns exec "${HOSTS[0]}" "$APPS/deepbin_sim" --lcm-url "$URL" --allow-off-host --worker-id 0 --seed 5 --items 6 \
  --action-timeout-s 0.3 >"$WORK/sim0.log" 2>&1 &
SIM0=$!
PIDS+=("$SIM0")
"$IP" netns exec "${HOSTS[1]}" "$APPS/deepbin_sim" --lcm-url "$URL" --allow-off-host --worker-id 1 --seed 5 --items 6 \
  --action-timeout-s 0.3 >"$WORK/sim1.log" 2>&1 &
PIDS+=($!)
"$IP" netns exec "${HOSTS[2]}" "$APPS/deepbin_agent" --lcm-url "$URL" --allow-off-host --policy dqn --train --workers 2 \
  --steps 1000000 --checkpoint-every 1000000 --seed 3 --timeout-s 0.5 --worker-timeout-s 2 \
  --health-log-every-s 0.5 --out "$WORK/agent_out" >"$WORK/agent.log" 2>&1 &
AGENT=$!
PIDS+=("$AGENT")

# Steps of worker $1 in the agent's latest health line (0 before any).
steps_of() {
  grep -o "health worker $1: [A-Za-z]*, [0-9]* states, [0-9]* steps" "$WORK/agent.log" 2>/dev/null | tail -n 1 |
    sed -n 's/.* \([0-9]*\) steps$/\1/p' | grep . || echo 0
}
health_of() {
  grep -o "health worker $1: [A-Za-z]*" "$WORK/agent.log" 2>/dev/null | tail -n 1 | sed 's/.*: //'
}
wait_until() {  # wait_until SECONDS COMMAND...: polls every 0.25 s
  local end=$((SECONDS + $1))
  shift
  while [ $SECONDS -lt $end ]; do
    "$@" && return 0
    kill -0 "$AGENT" 2>/dev/null || fail "the agent exited"
    sleep 0.25
  done
  return 1
}
both_stepping() { [ "$(steps_of 0)" -ge 5 ] && [ "$(steps_of 1)" -ge 5 ]; }
wait_until 120 both_stepping || fail "training steps did not arrive from both hosts (worker 0: $(steps_of 0), worker 1: $(steps_of 1))"
echo "steps from both hosts: worker 0 (host 1) $(steps_of 0), worker 1 (host 2) $(steps_of 1)"

# Host 1's simulator dies: worker 0 must be reported unhealthy, worker 1 must go on.
kill -KILL "$SIM0"
wait "$SIM0" 2>/dev/null
worker0_unhealthy() { [ "$(health_of 0)" = UNHEALTHY ]; }
wait_until 30 worker0_unhealthy || fail "worker 0 was not reported unhealthy after its simulator was killed"
AFTER_LOSS="$(steps_of 1)"
worker1_goes_on() { [ "$(steps_of 1)" -ge $((AFTER_LOSS + 5)) ]; }
wait_until 60 worker1_goes_on || fail "worker 1 stopped after host 1's worker was killed ($AFTER_LOSS -> $(steps_of 1) steps)"
echo "after killing host 1's simulator: worker 0 $(health_of 0), worker 1 $AFTER_LOSS -> $(steps_of 1) steps"
# Host 1's simulator restarted (episode ids from the time, so they do not repeat): it rejoins.
STEPS0="$(steps_of 0)"
"$IP" netns exec "${HOSTS[0]}" "$APPS/deepbin_sim" --lcm-url "$URL" --allow-off-host --worker-id 0 --seed 5 --items 6 \
  --action-timeout-s 0.3 --first-episode "$(date +%s)" >"$WORK/sim0_restarted.log" 2>&1 &
PIDS+=($!)
worker0_rejoined() { [ "$(health_of 0)" = healthy ] && [ "$(steps_of 0)" -ge $((STEPS0 + 5)) ]; }
wait_until 60 worker0_rejoined || fail "host 1's restarted simulator did not rejoin (worker 0: $(health_of 0), $STEPS0 -> $(steps_of 0) steps)"
echo "host 1's simulator restarted: worker 0 $(health_of 0), $STEPS0 -> $(steps_of 0) steps"
# Nothing else broke: both planners and the remaining simulator still run.
for pid in "${PIDS[@]}"; do
  [ "$pid" = "$SIM0" ] && continue
  kill -0 "$pid" 2>/dev/null || fail "process $pid exited"
done
echo "PASSED"
exit 0
