# Source this file (bash) to use the workspace: `source env.sh`.
# It activates .venv, puts the venv's ROS 2 Jazzy on AMENT_PREFIX_PATH, sources the colcon
# install and keeps DDS discovery on this machine unless you chose otherwise.
_fish_root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [ ! -f "$_fish_root/install/setup.bash" ]; then
    echo "env.sh: workspace not built; run 'make build' first" >&2
    return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_fish_root/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
# shellcheck disable=SC1091
source "$_fish_root/install/setup.bash"
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
export ROS_HOME=${ROS_HOME:-$_fish_root/log/ros_home}
# The `fish` command (scenario runner, plots, bag info) is installed with the nodes.
case ":$PATH:" in
    *":$_fish_root/install/fish_bringup/lib/fish_bringup:"*) ;;
    *) export PATH="$_fish_root/install/fish_bringup/lib/fish_bringup:$PATH" ;;
esac
unset _fish_root
