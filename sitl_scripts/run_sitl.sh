#!/usr/bin/env bash
# Upload a mission to a real ArduPilot SITL (not used by the tests).
#
#   sitl_scripts/run_sitl.sh MISSION [LAT LON ALT_AMSL]
#
# MISSION is a .plan (once riskroute reads .plan) or a riskroute Mission .json. Starts
# `arducopter` SITL at the given home (default: the mission's home is NOT read here; pass the
# scenario origin) with its MAVLink port on tcp:5760, uploads mission, fence and rally with
# riskroute, downloads it back, and stops SITL.
#
# Needs: an ArduPilot build (ARDUPILOT_DIR=~/ardupilot, binary build/sitl/bin/arducopter),
# RISKROUTE_BIN (default target/debug/riskroute). SITL's default is no signing.
set -euo pipefail
MISSION=${1:?usage: run_sitl.sh MISSION [LAT LON ALT]}
LAT=${2:-47.397742}; LON=${3:-8.545594}; ALT=${4:-488}
ARDUPILOT_DIR=${ARDUPILOT_DIR:-$HOME/ardupilot}
BIN=${RISKROUTE_BIN:-target/debug/riskroute}
SITL="$ARDUPILOT_DIR/build/sitl/bin/arducopter"
[ -x "$SITL" ] || { echo "no $SITL (./waf configure --board sitl && ./waf copter)"; exit 2; }
WORK=$(mktemp -d)
trap 'kill "$SITL_PID" 2>/dev/null || true; wait "$SITL_PID" 2>/dev/null || true; rm -rf "$WORK"' EXIT
( cd "$WORK" && exec "$SITL" --model + --speedup 1 --home "$LAT,$LON,$ALT,0" \
    --defaults "$ARDUPILOT_DIR/Tools/autotest/default_params/copter.parm" ) > "$WORK/sitl.log" 2>&1 &
SITL_PID=$!
sleep 3
case "$MISSION" in
  *.plan) SRC=(--plan "$MISSION") ;;
  *) SRC=(--mission-json "$MISSION") ;;
esac
"$BIN" upload --connect tcpout:127.0.0.1:5760 "${SRC[@]}" --fence --rally --heartbeat-timeout-ms 20000
"$BIN" download --connect tcpout:127.0.0.1:5760 --out "$WORK/back.json"
echo "read back: $(grep -c '"command"' "$WORK/back.json") items"
