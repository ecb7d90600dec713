# Source this file (bash) to get the project's environment in a shell:
#   source scripts/env.sh
# It does not install anything: run scripts/bootstrap first.
_rehab_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export REHAB_ROOT="$_rehab_root"
export VIRTUAL_ENV="$REHAB_ROOT/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
# The ROS 2 wheels install their prefix into the venv itself.
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Localhost-only discovery: two runs on one machine pick different domain ids.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if [ -f "$REHAB_ROOT/ros_ws/install/local_setup.bash" ]; then
  # colcon's setup scripts reference unset variables; source them leniently.
  _rehab_u=$(set +o | grep nounset); set +u
  COLCON_CURRENT_PREFIX="$REHAB_ROOT/ros_ws/install" . "$REHAB_ROOT/ros_ws/install/local_setup.bash"
  eval "$_rehab_u"; unset _rehab_u
fi
unset _rehab_root
