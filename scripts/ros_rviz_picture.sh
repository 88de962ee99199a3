#!/usr/bin/env bash
# The picture of docs/ROS.md: RViz (under Xvfb) showing a simulated HDL-64E drive played from a
# bag and lidarcast-ros's predicted step 5 from lidarcast-server on the shipped default model.
# Needs rviz, xvfb and imagemagick (scripts/setup.sh --all). Usage: ros_rviz_picture.sh [BUILD] [PNG]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
png=${2:-$root/docs/ros_rviz_step5.png}
work=$(mktemp -d)
pids=()
cleanup() {
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

/usr/bin/python3 -c "
import sys; sys.path.insert(0, '$root/tests/integration')
import ros_node_test as t
t.write_drive_bag('$build', '$work', 60, [])
"
ros_port=$(free_port); server_port=$(free_port)
export ROS_MASTER_URI=http://127.0.0.1:$ros_port ROS_HOME=$work ROS_IP=127.0.0.1
roscore -p "$ros_port" > "$work/roscore.log" 2>&1 & pids+=($!)
"$build/server/lidarcast-server" --model "$root/models/fusion-hdl64e-64x2048.lcm" \
  --address "127.0.0.1:$server_port" --metrics_port 0 > "$work/server.log" 2>&1 & pids+=($!)
for _ in $(seq 1 300); do
  "$build/client/lidarcast-client" --target "127.0.0.1:$server_port" --health > /dev/null 2>&1 && break
  sleep 0.2
done
until rostopic list > /dev/null 2>&1; do sleep 0.2; done
"$build/client/lidarcast-ros" points:=/velodyne_points "_target:=127.0.0.1:$server_port" \
  _pose_source:=tf _fixed_frame:=odom > "$work/node.log" 2>&1 & pids+=($!)
Xvfb :77 -screen 0 1280x800x24 > "$work/xvfb.log" 2>&1 & pids+=($!)
sleep 1
DISPLAY=:77 rviz -d "$root/client/ros/lidarcast.rviz" > "$work/rviz.log" 2>&1 & pids+=($!)
sleep 8
# Plays the drive once at half its 10 Hz: two cores that also render RViz in software answer every
# scan then (at 10 Hz they drop some). The node's report and the screenshot come from its second half.
rosbag play -q -r "${LIDARCAST_PICTURE_RATE:-0.5}" "$work/drive.bag" > /dev/null 2>&1 & player=$!
sleep 8
rostopic echo -n 1 /diagnostics > "$work/diagnostics.txt" 2>/dev/null
DISPLAY=:77 import -window root "$png"
convert "$png" -colors 96 "PNG8:$png"  # half the size, no visible change
wait "$player" || true
grep -h "lidarcast-ros" "$work/node.log" | tail -3
awk '/key:/ {k = $2} /value:/ {print k, $2}' "$work/diagnostics.txt" | tr -d '"' |
  grep -E "^(scans_received|scans_sent|scans_dropped|predictions|latency_(mean|p50|p95)_ms) "
echo "wrote $png"
