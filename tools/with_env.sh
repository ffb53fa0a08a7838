#!/usr/bin/env bash
# Run a command inside the workspace environment (env.sh), with DDS on loopback and a
# ROS_HOME under runs/ unless the caller chose otherwise.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_HOME=${ROS_HOME:-$root/runs/ros_home}
mkdir -p "$ROS_HOME"
# colcon's generated setup scripts read unset variables: source them without -u.
set +u
# shellcheck disable=SC1091
source "$root/env.sh"
set -u
exec "$@"
